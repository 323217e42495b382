"""Scenario YAML: safe loading, the YAML 1.2 core schema, no duplicate keys, bounded aliases and depth.

PyYAML implements YAML 1.1, in which ``yes``/``no``/``on``/``off`` are booleans, ``010`` is the
octal 8, ``1:30`` is the sexagesimal 90 and ``1e-6`` (no dot) is a string. Scenario files are read
with the YAML 1.2 core schema instead:

* ``true``/``True``/``TRUE`` and ``false``/``False``/``FALSE`` are the only booleans;
* ``null``/``Null``/``NULL``/``~`` and an empty value are null;
* integers are decimal (``010`` is 10, a sign is allowed), ``0o17`` (octal) or ``0x1F`` (hex);
* floats are ``1.5``, ``.5``, ``1.``, ``1e-6``, ``1E3``, ``-2.5e+3``, ``.inf``, ``-.inf``, ``.nan``;
* everything else is text.

Only the core tags are allowed (``!!str``, ``!!int``, ``!!float``, ``!!bool``, ``!!null``,
``!!seq``, ``!!map``); ``!!python/...``, ``!!binary``, ``!!timestamp``, ``!custom`` and the like are
refused, as are duplicate keys, keys that are not text and YAML 1.1 merge keys (``<<``). Aliases
may add at most ``MAX_ALIAS_NODES`` nodes to the document (so a few hundred bytes of nested
aliases, a "billion laughs", fail at once) and may not refer to a node that contains them;
collections may nest at most ``MAX_DEPTH`` levels.

``load`` returns the composed node tree (for line and column marks) and the plain data built from
it; every problem is a ``ScenarioError`` at ``FILE:LINE:COLUMN: key.path: message``.
"""

from __future__ import annotations

import re
from typing import Any

import yaml
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from auvctl.core.errors import ScenarioError

MAX_ALIAS_NODES = 10_000
MAX_DEPTH = 64

_TAG = "tag:yaml.org,2002:"
STR, INT, FLOAT, BOOL, NULL, SEQ, MAP = (_TAG + t for t in ("str", "int", "float", "bool", "null", "seq", "map"))
_SCALAR_TAGS = {STR, INT, FLOAT, BOOL, NULL}

_NULL_RE = re.compile(r"(?:null|Null|NULL|~|)\Z")
_TRUE, _FALSE = ("true", "True", "TRUE"), ("false", "False", "FALSE")
_BOOL_RE = re.compile(r"(?:true|True|TRUE|false|False|FALSE)\Z")
_INT_RE = re.compile(r"(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)\Z")
_FLOAT_RE = re.compile(r"(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))\Z")

_KIND = {STR: "text", INT: "a number", FLOAT: "a number", BOOL: "a boolean", NULL: "null"}


def tag_name(tag: str) -> str:
    """``tag:yaml.org,2002:python/name`` as written in a file: ``!!python/name``."""
    return "!!" + tag[len(_TAG):] if tag.startswith(_TAG) else tag


class BadScalar(ValueError):
    """A scalar whose text does not fit its (explicit or resolved) tag."""


def scalar_value(tag: str, text: str) -> Any:
    """The value of a scalar of a core-schema ``tag``; ``BadScalar`` if ``text`` does not fit it."""
    if tag == STR:
        return text
    if tag == NULL:
        if _NULL_RE.match(text):
            return None
        raise BadScalar(f"'{text}' is not null (null, ~ or nothing)")
    if tag == BOOL:
        if text in _TRUE or text in _FALSE:
            return text in _TRUE
        raise BadScalar(f"'{_short(text)}' is not a boolean (true or false)")
    if tag == INT:
        if not _INT_RE.match(text):
            raise BadScalar(f"'{_short(text)}' is not an integer")
        try:
            if text.startswith("0o"):
                return int(text[2:], 8)
            if text.startswith("0x"):
                return int(text[2:], 16)
            return int(text, 10)
        except ValueError:  # more digits than Python converts (sys.get_int_max_str_digits)
            raise BadScalar(f"number too long ({len(text)} characters)") from None
    if tag == FLOAT:
        if not _FLOAT_RE.match(text):
            raise BadScalar(f"'{_short(text)}' is not a number")
        lowered = text.lower()
        if lowered.endswith(".inf"):
            return float("-inf") if text.startswith("-") else float("inf")
        if lowered == ".nan":
            return float("nan")
        return float(text)
    raise BadScalar(f"the tag {tag_name(tag)} is not allowed")


def _short(text: str, limit: int = 40) -> str:
    return text if len(text) <= limit else text[:limit] + "..."


class Rejected(yaml.MarkedYAMLError):
    """Valid YAML that a scenario file may not contain (as opposed to a syntax error)."""

    def __init__(self, problem: str, mark: yaml.Mark | None, key_path: str | None = None, hint: str | None = None):
        super().__init__(problem=problem, problem_mark=mark)
        self.key_path = key_path
        self.hint = hint


class StrictLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` with the YAML 1.2 core schema, only core tags, and bounded aliases and depth.

    Usable on its own (``yaml.load(text, Loader=StrictLoader)``); ``load`` adds key paths to the errors.
    PyYAML's own ``SafeLoader`` is left as it is: the resolver and constructor tables are this class's own.
    """

    yaml_implicit_resolvers: dict = {}
    yaml_constructors: dict = {}
    yaml_multi_constructors: dict = {}

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0
        self._open: set[str] = set()  # anchors whose node is still being composed
        self._sizes: dict[int, int] = {}  # id(node) -> size with aliases expanded
        self._expanded = 0  # nodes added by aliases so far
        self._path: list = []  # key path of the node being composed

    def _key_path(self, index: Any) -> str | None:
        """The key path of the node composed at ``index`` (a key node, a list index, None for keys)."""
        parts = self._path + ([index.value if isinstance(index, ScalarNode) else index] if index is not None else [])
        return _dotted(parts)

    # Composing: depth, recursive aliases, alias expansion.

    def compose_node(self, parent: Node | None, index: Any) -> Node:
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent):
            if event.anchor in self._open:
                raise Rejected(
                    f"the alias *{event.anchor} is inside the node it refers to (a recursive structure)",
                    event.start_mark, self._key_path(index),
                )
            node = super().compose_node(parent, index)
            self._expanded += self._size(node)
            if self._expanded > MAX_ALIAS_NODES:
                raise Rejected(
                    f"aliases expand to more than {MAX_ALIAS_NODES} nodes", event.start_mark, self._key_path(index),
                    hint="nested aliases multiply (a 'billion laughs'); write the values out",
                )
            return node
        if self._depth >= MAX_DEPTH:
            raise Rejected(f"nested more than {MAX_DEPTH} levels deep", event.start_mark, self._key_path(index))
        anchor = event.anchor
        self._depth += 1
        if anchor is not None:
            self._open.add(anchor)
        if index is not None:
            self._path.append(index.value if isinstance(index, ScalarNode) else index)
        try:
            return super().compose_node(parent, index)
        finally:
            if index is not None:
                self._path.pop()
            self._depth -= 1
            self._open.discard(anchor)

    def _size(self, node: Node) -> int:
        size = self._sizes.get(id(node))
        if size is None:
            if isinstance(node, SequenceNode):
                size = 1 + sum(self._size(item) for item in node.value)
            elif isinstance(node, MappingNode):
                size = 1 + sum(self._size(k) + self._size(v) for k, v in node.value)
            else:
                size = 1
            self._sizes[id(node)] = size
        return size

    # Constructing: core-schema scalars; mappings without duplicate, non-text or merge keys.

    def construct_core_scalar(self, node: Node) -> Any:
        if not isinstance(node, ScalarNode):
            raise Rejected(f"the tag {tag_name(node.tag)} does not fit a {_shape(node)}", node.start_mark)
        try:
            return scalar_value(node.tag, node.value)
        except BadScalar as exc:
            raise Rejected(str(exc), node.start_mark) from None

    def construct_mapping(self, node: Node, deep: bool = False) -> dict:
        if not isinstance(node, MappingNode):
            raise Rejected(f"the tag {tag_name(node.tag)} does not fit a {_shape(node)}", node.start_mark)
        problem = _key_problems(node)
        if problem:
            raise Rejected(problem[1], problem[0].start_mark)
        return {self.construct_object(k, deep=deep): self.construct_object(v, deep=deep) for k, v in node.value}

    def construct_undefined(self, node: Node) -> Any:
        raise Rejected(_tag_problem(node), node.start_mark, hint=_TAG_HINT)


_TAG_HINT = "scenario files hold plain values: numbers, text, true/false, null, lists and mappings"


def _dotted(parts: list | tuple, limit: int = 12) -> str | None:
    """``a.b.0.c``; paths deeper than ``limit`` are cut short with ``...``."""
    text = ".".join(str(p) for p in parts[:limit]) + ("..." if len(parts) > limit else "")
    return text or None


def _shape(node: Node) -> str:
    return {ScalarNode: "single value", SequenceNode: "list", MappingNode: "mapping"}[type(node)]


def _tag_problem(node: Node) -> str:
    return f"the tag {tag_name(node.tag)} is not allowed"


def _key_problems(node: MappingNode) -> tuple[Node, str, str | None] | None:
    """The first key of ``node`` that is not unique plain text: (key node, message, key or None) or None."""
    seen: dict[str, int] = {}
    for key_node, _ in node.value:
        if not isinstance(key_node, ScalarNode):
            return key_node, f"a key must be text, not a {_shape(key_node)}", None
        if key_node.tag != STR:
            kind = _KIND.get(key_node.tag, tag_name(key_node.tag))
            return key_node, f"the key '{_short(key_node.value)}' is {kind}, not text; put it in quotes", key_node.value
        key = key_node.value
        if key == "<<" and key_node.style is None:
            return key_node, "merge keys ('<<') are YAML 1.1 and not supported; write the keys out", key
        if key in seen:
            return key_node, f"duplicate key '{_short(key)}' (first at line {seen[key]})", key
        seen[key] = key_node.start_mark.line + 1
    return None


for _tag in _SCALAR_TAGS:
    StrictLoader.add_constructor(_tag, StrictLoader.construct_core_scalar)
StrictLoader.add_constructor(SEQ, yaml.SafeLoader.construct_yaml_seq)
StrictLoader.add_constructor(MAP, yaml.SafeLoader.construct_yaml_map)
StrictLoader.add_constructor(None, StrictLoader.construct_undefined)

# Resolvers in order of precedence: an int (``10``) also matches the float pattern.
StrictLoader.add_implicit_resolver(NULL, _NULL_RE, ["~", "n", "N", ""])
StrictLoader.add_implicit_resolver(BOOL, _BOOL_RE, list("tTfF"))
StrictLoader.add_implicit_resolver(INT, _INT_RE, list("-+0123456789"))
StrictLoader.add_implicit_resolver(FLOAT, _FLOAT_RE, list("-+.0123456789"))


def _check(node: Node, path: tuple, done: set[int]) -> None:
    """Tags, keys and scalar values of the tree at ``node``, with the key path of the first problem."""
    if id(node) in done:  # an aliased node, already checked where it was defined
        return
    done.add(id(node))
    key_path = _dotted(path)
    allowed = {ScalarNode: _SCALAR_TAGS, SequenceNode: {SEQ}, MappingNode: {MAP}}[type(node)]
    if node.tag not in allowed:
        if node.tag in _SCALAR_TAGS | {SEQ, MAP}:
            raise Rejected(f"the tag {tag_name(node.tag)} does not fit a {_shape(node)}", node.start_mark, key_path)
        raise Rejected(_tag_problem(node), node.start_mark, key_path, hint=_TAG_HINT)
    if isinstance(node, ScalarNode):
        try:
            scalar_value(node.tag, node.value)
        except BadScalar as exc:
            raise Rejected(str(exc), node.start_mark, key_path) from None
    elif isinstance(node, SequenceNode):
        for i, item in enumerate(node.value):
            _check(item, path + (i,), done)
    else:
        problem = _key_problems(node)
        if problem:
            key_node, message, key = problem
            raise Rejected(message, key_node.start_mark, _dotted(path if key is None else path + (key,)))
        for key_node, value_node in node.value:
            _check(value_node, path + (key_node.value,), done)


def _unshare(data: Any) -> Any:
    """A copy in which no list or dict appears twice (aliases), so that changing one place changes only it."""
    if isinstance(data, dict):
        return {k: _unshare(v) for k, v in data.items()}
    if isinstance(data, list):
        return [_unshare(v) for v in data]
    return data


def _compose(text: str) -> tuple[Node | None, Any]:
    """Compose, check and construct ``text``; raises PyYAML's errors (``Rejected`` for policy)."""
    loader = StrictLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None, None
        _check(node, (), set())
        return node, _unshare(loader.construct_document(node))
    finally:
        loader.dispose()


def _located(exc: yaml.YAMLError, text: str) -> tuple[int | None, int | None]:
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    if mark is not None:
        return mark.line + 1, mark.column + 1
    position = getattr(exc, "position", None)  # ReaderError: a character index
    if isinstance(position, int):
        line_start = text.rfind("\n", 0, position) + 1
        return text.count("\n", 0, position) + 1, position - line_start + 1
    return None, None


def _syntax_error(exc: yaml.YAMLError, text: str, file: str) -> ScenarioError:
    line, column = _located(exc, text)
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    if problem == "but found another document":
        problem = "a scenario file holds one document; found a second one ('---')"
    if isinstance(exc, yaml.reader.ReaderError):
        problem = f"character #x{exc.character:04x} is not allowed in YAML" if isinstance(exc.character, int) else problem
    hint = None
    if "\\t" in problem or "\t" in problem:
        hint = "indent with spaces; YAML does not allow tabs there"
    elif problem in ("mapping values are not allowed here", "could not find expected ':'") or problem.startswith("expected <block end>"):
        hint = "check the indentation of this line and the ones above it"
    return ScenarioError(file, f"not valid YAML: {problem}", line=line, column=column, hint=hint)


def _rejected_error(exc: Rejected, text: str, file: str) -> ScenarioError:
    line, column = _located(exc, text)
    return ScenarioError(file, exc.problem, line=line, column=column, key_path=exc.key_path, hint=exc.hint)


def load(text: str, file: str = "<string>") -> tuple[Node | None, Any]:
    """The composed node tree of ``text`` (None when empty) and its data; errors are ``ScenarioError``."""
    try:
        return _compose(text)
    except Rejected as exc:
        raise _rejected_error(exc, text, file) from None
    except yaml.YAMLError as exc:
        raise _syntax_error(exc, text, file) from None
    except RecursionError:  # MAX_DEPTH guards the composer; this is a last resort
        raise ScenarioError(file, f"nested more than {MAX_DEPTH} levels deep") from None


def load_value(text: str, source: str = "--set", key_path: str | None = None) -> Any:
    """A ``--set`` value: YAML (same dialect and limits) when it parses, else the text itself.

    Text that is not valid YAML (``a: b: c``) is taken literally; valid YAML that a scenario may not
    contain (a ``!!python`` tag, a duplicate key, a number too long) is a ``ScenarioError``.
    """
    try:
        return _compose(text)[1]
    except Rejected as exc:
        where = ".".join(p for p in (key_path, exc.key_path) if p) or None
        raise ScenarioError(source, exc.problem, key_path=where, hint=exc.hint) from None
    except (yaml.YAMLError, RecursionError):
        return text


class StrictDumper(yaml.SafeDumper):
    """``yaml.SafeDumper`` that also quotes text that YAML 1.2 would read as something else (``0o17``, ``1e3``).

    PyYAML quotes text by its YAML 1.1 rules only; with this dumper, text resolves to text under
    both YAML 1.1 and ``StrictLoader``, so dumped data loads back unchanged.
    """

    yaml_implicit_resolvers: dict = {}


for _first, _resolvers in yaml.SafeDumper.yaml_implicit_resolvers.items():
    for _tag, _regexp in _resolvers:
        StrictDumper.add_implicit_resolver(_tag, _regexp, [_first])
for _first, _resolvers in StrictLoader.yaml_implicit_resolvers.items():
    for _tag, _regexp in _resolvers:
        StrictDumper.add_implicit_resolver(_tag, _regexp, [_first])


def dump(data: Any) -> str:
    """``data`` as block YAML in key order, readable back by ``load`` to the same values."""
    return yaml.dump(data, Dumper=StrictDumper, sort_keys=False)
