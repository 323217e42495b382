"""A study folder's rows as a pandas DataFrame, for notebooks: a sweep's manifest, a tune's history.

Nested fields are flattened with dots (``metrics.pos_err_max``, ``params.k1``, ``values.current.vx``),
as ``pandas.json_normalize`` names them; a non-finite metric that a row stores as null with its
``metrics_status`` comes back as its value (inf, NaN). Needs pandas (the ``data`` extra).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from auvctl.core.strict_json import NONFINITE
from auvctl.result import optional_module

if TYPE_CHECKING:
    import pandas


def rows_frame(rows: list[dict], what: str) -> pandas.DataFrame:
    """JSON rows as one flat DataFrame, each row's non-finite metrics restored from its ``metrics_status``."""
    pd = optional_module("pandas", what)
    restored = [{**row, "metrics": {**(row.get("metrics") or {}),
                                    **{k: NONFINITE[v] for k, v in (row.get("metrics_status") or {}).items()}}}
                for row in rows]
    frame = pd.json_normalize(restored)
    return frame.drop(columns=[c for c in frame.columns if c.startswith("metrics_status")])


def read_sweep(folder: str | Path) -> pandas.DataFrame:
    """Every run of a sweep's folder (its ``manifest.jsonl``), one row each: run id, grid point and
    values, status, reason, metrics (``sweep_stats.read_manifest``: a run id's last line counts)."""
    from auvctl.analysis.sweep_stats import read_manifest

    return rows_frame([row.to_row() for row in read_manifest(folder)], "read_sweep()")


def read_tune(folder: str | Path) -> pandas.DataFrame:
    """Every evaluation of a tune's folder (its ``history.jsonl``), one row each, in the order they ran:
    parameters, objective and its terms as the history stores them."""
    from auvctl.studies.tune import read_history

    return rows_frame([row.to_row() for row in read_history(folder)], "read_tune()")
