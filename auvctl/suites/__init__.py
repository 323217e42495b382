"""The benchmark suites shipped as package data, one folder per version (``auv-track-v1/``: ``suite.yaml``,
``scenarios/``, ``cases/``); read by ``auvctl.studies.suite_spec``. No code: a suite is frozen data."""
