"""Tables on narrow terminals (issue 25 item 7): a table wider than the terminal is split into parts
that fit, each repeating its key columns, with a note; no cell is cut to '…'; off a terminal nothing
is wrapped (one table, however wide)."""

from __future__ import annotations

import io

import pytest
from rich.console import Console

from auvctl.analysis.render import Column, Table
from auvctl.cli import console
from auvctl.cli.console import print_table, table_parts


def wide_table(n: int = 12) -> Table:
    """Two key columns and ``n`` numeric ones, each 10 characters wide (13 with its frame)."""
    values = [Column(f"value{i:05d}", right=True) for i in range(n)]
    return Table("t", [Column("controller"), Column("metric"), *values],
                 [["neso_backs", "pos_err_mx", *[f"{13.123456 + i:10.6f}" for i in range(n)]]])


def test_parts_fit_and_repeat_the_keys():
    # keys: 2 x 13 + 1 = 27 characters; each numeric column 13: (80 - 27) // 13 = 4 per part
    parts = table_parts(wide_table(), 80)
    assert [len(p) for p in parts] == [6, 6, 6]
    assert all(p[:2] == [0, 1] for p in parts)
    assert [i for p in parts for i in p[2:]] == list(range(2, 14))  # every column once, in order
    assert table_parts(wide_table(), 1 + 14 * 13) == [list(range(14))]  # it fits: one part
    assert table_parts(wide_table(), 30) == [list(range(14))]  # keys + one column do not fit: Rich folds


@pytest.fixture
def terminal(monkeypatch):
    buf = io.StringIO()
    monkeypatch.setattr(console, "out", Console(file=buf, width=80, force_terminal=True, color_system=None,
                                                markup=False, highlight=False))
    return buf


def test_a_wide_table_on_a_terminal_is_split_with_a_note(terminal, capsys):
    print_table(wide_table())
    text = terminal.getvalue()
    lines = text.splitlines()
    assert max(len(line) for line in lines) <= 80 and "…" not in text
    assert all(f"{13.123456 + i:10.6f}" in text for i in range(12))  # every value shown whole
    assert text.count("neso_backs") == 3
    assert "the table is split into 3 parts to fit 80 columns" in capsys.readouterr().err


def test_off_a_terminal_the_table_is_whole(capsys):
    print_table(wide_table())
    captured = capsys.readouterr()
    assert captured.out.count("neso_backs") == 1 and max(len(line) for line in captured.out.splitlines()) > 80
    assert "split" not in captured.err
