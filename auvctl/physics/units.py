"""Angles as scenario files write them: a plain number is radians; text is a constant expression with
an optional unit, ``90 deg``, ``1.5708 rad``, ``pi/2``, ``-(180 - 45) deg``.

The expression is read by a small recursive-descent parser (numbers, ``pi``, ``+ - * /``, parentheses,
unary minus), never by ``eval``. Every angle-valued key is declared with ``Angle`` (``is_angle`` finds
them), so one form is accepted everywhere and the JSON Schema says so.
"""

from __future__ import annotations

import math
import re
from typing import Annotated, Any, get_args, get_origin

from pydantic import BeforeValidator, WithJsonSchema
from pydantic.fields import FieldInfo

ANGLE_UNITS = {"rad": 1.0, "deg": math.pi / 180.0}  # [rad] per unit
FULL_TURN = 2.0 * math.pi  # [rad]; a plain number beyond it in an angle key is likely degrees (the lint)
MAX_EXPRESSION = 200  # characters: an angle is a short text
_TOKEN = re.compile(r"\s*(?:(?P<num>(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?)"
                    r"|(?P<name>[A-Za-z_]+)|(?P<op>[-+*/()]))")
ANGLE_PATTERN = r"^\s*[-+*/().0-9eEpi\s]+(deg|rad)?\s*$"  # the JSON Schema's (looser) view of the same text
ANGLE_SCHEMA = {"anyOf": [{"type": "number"}, {"type": "string", "pattern": ANGLE_PATTERN}]}


class ExpressionError(ValueError):
    """Text that is not a constant expression; ``column`` (1-based) is where reading it stopped."""

    def __init__(self, text: str, column: int, why: str) -> None:
        super().__init__(f"cannot read {text!r} as an angle: {why} at character {column}; write a number "
                         "(radians), a number and a unit ('90 deg', '1.5708 rad') or an expression such as 'pi/2'")
        self.column = column
        self.why = why


class _Parser:
    """expr := term (('+' | '-') term)*; term := unary (('*' | '/') unary)*; unary := '-' unary | '+' unary | atom;
    atom := number | 'pi' | '(' expr ')'."""

    def __init__(self, text: str) -> None:
        self.text = text
        self.tokens: list[tuple[str, str, int]] = []
        pos = 0
        while pos < len(text) and text[pos:].strip():
            m = _TOKEN.match(text, pos)
            if m is None:
                raise ExpressionError(text, pos + 1 + len(text[pos:]) - len(text[pos:].lstrip()), "unexpected text")
            kind = m.lastgroup or ""
            self.tokens.append((kind, m.group(kind), m.start(kind) + 1))
            pos = m.end()
        self.i = 0

    def peek(self) -> tuple[str, str, int]:
        return self.tokens[self.i] if self.i < len(self.tokens) else ("end", "", len(self.text) + 1)

    def take(self) -> tuple[str, str, int]:
        token = self.peek()
        self.i += 1
        return token

    def expr(self) -> float:
        value = self.term()
        while self.peek()[1] in ("+", "-"):
            op = self.take()[1]
            value = value + self.term() if op == "+" else value - self.term()
        return value

    def term(self) -> float:
        value = self.unary()
        while self.peek()[1] in ("*", "/"):
            op = self.take()[1]
            column = self.peek()[2]
            right = self.unary()
            if op == "/" and right == 0.0:
                raise ExpressionError(self.text, column, "division by zero")
            value = value * right if op == "*" else value / right
        return value

    def unary(self) -> float:
        if self.peek()[1] in ("-", "+"):
            return -self.unary() if self.take()[1] == "-" else self.unary()
        return self.atom()

    def atom(self) -> float:
        kind, text, column = self.take()
        if kind == "num":
            return float(text)
        if kind == "name" and text == "pi":
            return math.pi
        if text == "(":
            value = self.expr()
            if self.take()[1] != ")":
                raise ExpressionError(self.text, self.tokens[self.i - 1][2] if self.i <= len(self.tokens)
                                      else len(self.text) + 1, "')' expected")
            return value
        what = "the text ends" if kind == "end" else f"{text!r} is not a number, pi or '('"
        raise ExpressionError(self.text, column, what)


def evaluate(text: str) -> float:
    """The value of the constant expression ``text`` (numbers, pi, + - * /, parentheses); ExpressionError if not one."""
    if len(text) > MAX_EXPRESSION:
        raise ExpressionError(text[:20] + "...", 1, f"longer than {MAX_EXPRESSION} characters")
    parser = _Parser(text)
    value = parser.expr()
    kind, rest, column = parser.peek()
    if kind != "end":
        raise ExpressionError(text, column, f"{rest!r} is left over")
    if not math.isfinite(value):
        raise ExpressionError(text, 1, "the value is not finite")
    return value


def parse_angle(value: Any) -> Any:
    """An angle key's value in radians: text is ``EXPRESSION [deg|rad]``; anything else is left to the
    key's own validation (a plain number is radians)."""
    if not isinstance(value, str):
        return value
    text = value.strip()
    factor = 1.0
    for unit, per in ANGLE_UNITS.items():
        if text.endswith(unit):
            text, factor = text[: -len(unit)], per
            break
    try:
        return evaluate(text) * factor
    except ExpressionError as exc:  # name the text as written, unit included
        raise ExpressionError(value.strip(), exc.column, exc.why) from None


Angle = Annotated[float, BeforeValidator(parse_angle), WithJsonSchema(ANGLE_SCHEMA)]


def is_angle(field: FieldInfo) -> bool:
    """Whether a model field is declared ``Angle`` (or ``Angle | None``)."""
    return any(isinstance(m, BeforeValidator) and m.func is parse_angle
               for m in (*field.metadata, *_annotated_metadata(field.annotation)))


def _annotated_metadata(annotation: Any) -> list[Any]:
    """The ``Annotated`` metadata of ``annotation`` and of each member of a union in it."""
    if get_origin(annotation) is Annotated:
        return list(get_args(annotation)[1:])
    return [m for arg in get_args(annotation) for m in _annotated_metadata(arg)]
