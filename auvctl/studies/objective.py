"""Objective expressions and constraints of a tune: arithmetic over metric names, never ``eval``.

An objective (``pos_err_rms_after + 0.001*effort_T``) holds metric names, numbers, ``+ - * / **``,
unary minus, parentheses, ``min``, ``max`` and ``abs``; it is parsed with ``ast``, checked node by
node and evaluated by walking the tree. A constraint (``sat_frac_tau_r<=0.05``) is a *requirement*
that must hold: written like report's ``--fail-if`` thresholds and parsed by
``report.parse_threshold``, but in the opposite sense (there the comparison is the failure).
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable
from dataclasses import dataclass, field

from auvctl.analysis.metrics import METRICS
from auvctl.analysis.report import OPERATORS, Threshold, parse_threshold, unknown_metric
from auvctl.core.errors import AuvctlError

MAX_OBJECTIVE_CHARS = 2000


class ObjectiveUndefined(ValueError):
    """The objective has no value for these metrics (a metric is None or non-finite, 1/0, ...)."""


_BINARY = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b, ast.Mult: lambda a, b: a * b,
           ast.Div: lambda a, b: a / b, ast.Pow: math.pow}
# name -> (function, least arguments)
_FUNCTIONS: dict[str, tuple[Callable[..., float], int]] = {"min": (min, 2), "max": (max, 2), "abs": (abs, 1)}
_ALLOWED = "metric names, numbers, + - * / **, unary minus, parentheses, min(), max() and abs()"
_WORDS = {ast.Attribute: "attribute access ('.')", ast.Subscript: "indexing ('[]')", ast.Compare: "a comparison",
          ast.BoolOp: "'and'/'or'", ast.IfExp: "'if ... else'", ast.Lambda: "a lambda", ast.Starred: "'*' unpacking",
          ast.NamedExpr: "':='", ast.Mod: "'%'", ast.FloorDiv: "'//'", ast.MatMult: "'@'", ast.BitAnd: "'&'",
          ast.BitOr: "'|'", ast.BitXor: "'^'", ast.LShift: "'<<'", ast.RShift: "'>>'", ast.Not: "'not'",
          ast.Invert: "'~'", ast.UAdd: "unary plus"}


def _not_allowed(node: ast.AST) -> AuvctlError:
    what = _WORDS.get(type(node), type(node).__name__)
    return AuvctlError(f"{what} is not allowed in an objective; use {_ALLOWED}")


@dataclass(frozen=True)
class Objective:
    """A parsed objective expression: its text, the metrics it uses and its checked syntax tree."""

    text: str
    metrics: tuple[str, ...]
    tree: ast.expr = field(repr=False, compare=False)

    def evaluate(self, metrics: dict[str, float | None]) -> float:
        """The expression's value on ``metrics``; ``ObjectiveUndefined`` if it has none (finite)."""
        try:
            value = _eval(self.tree, metrics)
        except ObjectiveUndefined:
            raise
        except (ZeroDivisionError, OverflowError, ValueError) as exc:  # 1/0, math.pow's domain and range
            raise ObjectiveUndefined(f"the objective is undefined ({exc})") from None
        if not math.isfinite(value):
            raise ObjectiveUndefined(f"the objective is not finite ({value})")
        return value


def objective_terms(objective: Objective) -> list[Objective]:
    """The objective's top-level terms, so that their sum is the objective: ``a + 0.001*b - c`` gives
    ``a``, ``0.001 * b`` and ``-c``; an objective that is no sum is its one term."""
    def split(node: ast.expr, negative: bool) -> list[ast.expr]:
        if isinstance(node, ast.BinOp) and isinstance(node.op, (ast.Add, ast.Sub)):
            return split(node.left, negative) + split(node.right, negative != isinstance(node.op, ast.Sub))
        return [ast.UnaryOp(ast.USub(), node) if negative else node]

    out = []
    for node in split(objective.tree, False):
        names: list[str] = []
        _check(node, names)
        out.append(Objective(ast.unparse(node), tuple(dict.fromkeys(names)), node))
    return out


def parse_objective(text: str) -> Objective:
    """Parse an objective: metric names, numbers, + - * / **, unary minus, (), min, max, abs.

    The text is parsed with ``ast`` and checked node by node; it is later evaluated by walking the
    tree, never by ``eval``. A name that is not a metric or a disallowed construct is an ``AuvctlError``.
    """
    if len(text) > MAX_OBJECTIVE_CHARS:
        raise AuvctlError(f"the objective is longer than {MAX_OBJECTIVE_CHARS} characters")
    try:
        tree = ast.parse(text.strip(), mode="eval").body
    except SyntaxError as exc:
        raise AuvctlError(f"not a valid expression: {exc.msg} (column {exc.offset})") from None
    except (ValueError, RecursionError, MemoryError) as exc:
        raise AuvctlError(f"not a usable expression: {exc or 'too deeply nested'}") from None
    names: list[str] = []
    try:
        _check(tree, names)
    except RecursionError:
        raise AuvctlError("the objective is too deeply nested") from None
    return Objective(text, tuple(dict.fromkeys(names)), tree)


def _check(node: ast.AST, names: list[str]) -> None:
    """Refuse every node outside the objective's grammar; collect the metric names used."""
    if isinstance(node, ast.Constant):
        if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
            raise AuvctlError(f"{node.value!r} is not a number; an objective holds only numbers and metric names")
        try:
            finite = math.isfinite(float(node.value))
        except OverflowError:
            finite = False
        if not finite:
            raise AuvctlError(f"the number {node.value} is too large")
    elif isinstance(node, ast.Name):
        if node.id in _FUNCTIONS:
            raise AuvctlError(f"'{node.id}' is a function: call it, e.g. {node.id}(a, b)")
        if node.id not in METRICS:
            raise unknown_metric(node.id)
        names.append(node.id)
    elif isinstance(node, ast.BinOp):
        if type(node.op) not in _BINARY:
            raise _not_allowed(node.op)
        _check(node.left, names)
        _check(node.right, names)
    elif isinstance(node, ast.UnaryOp):
        if not isinstance(node.op, ast.USub):
            raise _not_allowed(node.op)
        _check(node.operand, names)
    elif isinstance(node, ast.Call):
        if isinstance(node.func, ast.Attribute):
            raise _not_allowed(node.func)
        name = node.func.id if isinstance(node.func, ast.Name) else None
        if name not in _FUNCTIONS:
            raise AuvctlError(f"calling {f'{name!r}' if name else 'that'} is not allowed in an objective: "
                              "only min, max and abs")
        if node.keywords:
            raise AuvctlError(f"{name}() takes no keyword arguments in an objective")
        if name == "abs" and len(node.args) != 1:
            raise AuvctlError("abs() takes one argument")
        if len(node.args) < _FUNCTIONS[name][1]:
            raise AuvctlError(f"{name}() takes two or more arguments")
        for arg in node.args:
            _check(arg, names)
    else:
        raise _not_allowed(node)


def _eval(node: ast.expr, metrics: dict[str, float | None]) -> float:
    """Walk a checked tree (see ``_check``) with the metrics' values."""
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
        return float(node.value)
    if isinstance(node, ast.Name):
        value = metrics.get(node.id)
        if value is None or not math.isfinite(value):
            raise ObjectiveUndefined(f"{node.id} is {'undefined' if value is None else value}")
        return float(value)
    if isinstance(node, ast.BinOp):
        return _BINARY[type(node.op)](_eval(node.left, metrics), _eval(node.right, metrics))
    if isinstance(node, ast.UnaryOp):
        return -_eval(node.operand, metrics)
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
        fn = _FUNCTIONS[node.func.id][0]
        return float(fn(*(_eval(arg, metrics) for arg in node.args)))
    raise TypeError(f"{type(node).__name__} is not a node of a checked objective")  # _check refuses it first


# ---------------------------------------------------------------------------------------------
# Constraints: requirements that must hold


def parse_constraint(text: str) -> Threshold:
    """``METRIC OP NUMBER`` that must *hold* (``sat_frac_tau_r<=0.05``), parsed like a threshold."""
    name = text.strip().split("<")[0].split(">")[0].strip()
    if name.isidentifier() and name not in METRICS:
        raise unknown_metric(name)
    try:
        return parse_threshold(text)
    except AuvctlError:
        raise AuvctlError(f"constraint '{text}': expected METRIC OP NUMBER with OP one of < <= > >= and a finite "
                          "NUMBER, a requirement that must hold, e.g. 'sat_frac_tau_r<=0.05'") from None


def shortfall(constraint: Threshold, value: float | None) -> float | None:
    """By how much ``value`` misses the requirement (0 on a strict limit or an undefined value); None if it holds."""
    if value is None or not math.isfinite(value):
        return 0.0
    if OPERATORS[constraint.op](value, constraint.limit):
        return None
    return abs(value - constraint.limit)
