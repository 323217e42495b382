"""``auvctl report``'s checks as JUnit XML, the format CI test reporters read (GitLab, Jenkins, GitHub).

One ``testsuite`` holds one ``testcase`` per check (``auvctl.analysis.report.Check``): its class name is
the log, its name the check (``run``, ``pos_err_max>5``, ``pos_err_max vs baseline``). A failed check
carries a ``failure`` whose message is the FAIL line's and whose text lists the value, the limit and
the baseline value; a skipped one a ``skipped`` with its reason. Text is XML 1.0 whatever the logs'
names hold: control characters, lone surrogates and U+FFFE/U+FFFF become visible escapes (``\\x1b``).
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from typing import assert_never

from auvctl.analysis.report import Check, CheckKind, Verdict
from auvctl.core.errors import printable, visible

SUITE = "auvctl report"
# What XML 1.0 forbids that ``printable`` leaves (it escapes the control characters but the newline).
NOT_XML = re.compile("[\ud800-\udfff\ufffe\uffff]")
FAILURE_TYPE = {CheckKind.RUN: "failed run", CheckKind.THRESHOLD: "threshold", CheckKind.BASELINE: "regression"}


def xml_text(text: str) -> str:
    """``text`` with every character XML 1.0 forbids (and every other control character but the
    newline) as a visible escape."""
    return NOT_XML.sub(lambda m: visible(m.group()), printable(text))


def junit_xml(checks: Sequence[Check], properties: Mapping[str, str] | None = None, suite: str = SUITE) -> str:
    """JUnit XML text of ``checks``: one testsuite (with ``properties``, e.g. the transient and the
    baseline), one testcase per check. Checks take no measurable time: every ``time`` is 0."""
    counts = {"tests": str(len(checks)), "failures": str(sum(c.failed for c in checks)), "errors": "0",
              "skipped": str(sum(c.verdict is Verdict.SKIPPED for c in checks)), "time": "0"}
    root = ET.Element("testsuites", {"name": xml_text(suite), **counts})
    testsuite = ET.SubElement(root, "testsuite", {"name": xml_text(suite), **counts})
    if properties:
        props = ET.SubElement(testsuite, "properties")
        for name, value in properties.items():
            ET.SubElement(props, "property", {"name": xml_text(name), "value": xml_text(value)})
    for check in checks:
        case = ET.SubElement(testsuite, "testcase", {"classname": xml_text(str(check.log)),
                                                     "name": xml_text(check.name), "time": "0"})
        match check.verdict:
            case Verdict.FAILED:
                failure = ET.SubElement(case, "failure", {"message": xml_text(check.message),
                                                          "type": FAILURE_TYPE[check.kind]})
                failure.text = xml_text("\n".join(f"{key}: {value}" for key, value in check.details().items())
                                        or check.message)
            case Verdict.SKIPPED:
                ET.SubElement(case, "skipped", {"message": xml_text(check.message)})
            case Verdict.PASSED:
                pass
            case _:
                assert_never(check.verdict)
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
