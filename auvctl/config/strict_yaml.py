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
collections may nest at most ``MAX_DEPTH`` levels, and a document may hold at most ``MAX_NODES``
values (keys, scalars and collections), so that no file under the size limit takes long to read.

Speed: PyYAML's pure-Python scanner and composer take about 5 s for a 1 MB file. Where PyYAML has
libyaml, ``load`` takes the events from libyaml's C parser and composes them with ``FastComposer``
(the same nodes, marks and checks as ``StrictLoader``; ``tests/core/test_bounds.py`` compares them). A
syntax error found by libyaml is reported by re-reading the text with PyYAML, in PyYAML's words,
unless it lies beyond ``PURE_RERUN_CHARS`` characters: then libyaml's words are kept, so that a
broken large file is refused as fast as a valid one is read.

``load`` returns the composed node tree (for line and column marks) and the plain data built from
it; every problem is a ``ScenarioError`` at ``FILE:LINE:COLUMN: key.path: message``.
"""

from __future__ import annotations

import collections
import contextlib
import functools
import gc
import re
from collections.abc import Iterator
from typing import Any

import yaml
from yaml.events import AliasEvent, MappingEndEvent, MappingStartEvent, ScalarEvent, SequenceEndEvent, StreamEndEvent
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from auvctl.core.errors import ScenarioError, shown

MAX_ALIAS_NODES = 10_000
MAX_DEPTH = 64
MAX_NODES = 250_000  # 1 MB of the most compact pieces is about 200,000 values
PURE_RERUN_CHARS = 200_000  # a libyaml syntax error before this offset is re-read with PyYAML

_TAG = "tag:yaml.org,2002:"
STR, INT, FLOAT, BOOL, NULL, SEQ, MAP = (_TAG + t for t in ("str", "int", "float", "bool", "null", "seq", "map"))
_SCALAR_TAGS = {STR, INT, FLOAT, BOOL, NULL}

_NULL_RE = re.compile(r"(?:null|Null|NULL|~|)\Z")
_TRUE, _FALSE = ("true", "True", "TRUE"), ("false", "False", "FALSE")
_BOOL_RE = re.compile(r"(?:true|True|TRUE|false|False|FALSE)\Z")
_INT_RE = re.compile(r"(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)\Z")
_FLOAT_RE = re.compile(
    r"(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))\Z"
)

_KIND = {STR: "text", INT: "a number", FLOAT: "a number", BOOL: "a boolean", NULL: "null"}


def tag_name(tag: str) -> str:
    """``tag:yaml.org,2002:python/name`` as written in a file: ``!!python/name``."""
    return "!!" + tag[len(_TAG):] if tag.startswith(_TAG) else tag


class BadScalar(ValueError):
    """A scalar whose text does not fit its (explicit or resolved) tag."""


@functools.lru_cache(maxsize=4096)
def scalar_value(tag: str, text: str) -> Any:
    """The value of a scalar of a core-schema ``tag``; ``BadScalar`` if ``text`` does not fit it.

    Cached: a scenario repeats its keys and many of its numbers, and every scalar is read twice."""
    if tag == STR:
        return text
    if tag == NULL:
        if _NULL_RE.match(text):
            return None
        raise BadScalar(f"'{_short(text)}' is not null (null, ~ or nothing)")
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
    return shown(text, limit)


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
        self._nodes = 0  # nodes composed so far (aliases not counted)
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
            self._expanded += tree_size(node, self._sizes)
            if self._expanded > MAX_ALIAS_NODES:
                raise Rejected(
                    f"aliases expand to more than {MAX_ALIAS_NODES} nodes", event.start_mark, self._key_path(index),
                    hint="nested aliases multiply (a 'billion laughs'); write the values out",
                )
            return node
        if self._depth >= MAX_DEPTH:
            raise Rejected(f"nested more than {MAX_DEPTH} levels deep", event.start_mark, self._key_path(index))
        self._nodes += 1
        if self._nodes > MAX_NODES:
            raise Rejected(*too_many_nodes(event.start_mark, self._key_path(index)))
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


def tree_size(node: Node, sizes: dict[int, int]) -> int:
    """Number of nodes of the tree at ``node`` with aliases expanded; ``sizes`` memoises by ``id``."""
    size = sizes.get(id(node))
    if size is None:
        if isinstance(node, SequenceNode):
            size = 1 + sum(tree_size(item, sizes) for item in node.value)
        elif isinstance(node, MappingNode):
            size = 1 + sum(tree_size(k, sizes) + tree_size(v, sizes) for k, v in node.value)
        else:
            size = 1
        sizes[id(node)] = size
    return size


def too_many_nodes(mark: yaml.Mark, key_path: str | None) -> tuple[str, yaml.Mark, str | None, str]:
    """The arguments of the ``Rejected`` for a document of more than ``MAX_NODES`` values."""
    return (f"more than {MAX_NODES} values (keys, numbers, lists, ...) in one file", mark, key_path,
            "a scenario this large is not read; split the trajectory or write fewer, longer pieces")


class FastComposer:
    """The node tree of ``text`` from libyaml's events, with ``StrictLoader``'s composing checks
    (recursive aliases, alias expansion, depth, node count) and its tag resolution.

    It builds what ``StrictLoader.get_single_node`` builds (PyYAML's ``Composer``: same nodes, tags,
    marks and styles) in about a fifth of the time; errors are ``Rejected`` or PyYAML's ``YAMLError``.
    """

    def __init__(self, text: str, loader: StrictLoader) -> None:
        self.events = yaml.cyaml.CParser(text)
        self.get_event, self.check_event = self.events.get_event, self.events.check_event
        self.resolve = loader.resolve
        self.plain_tags: dict[str, str] = {}  # resolved tag of each plain scalar's text
        self.anchors: dict[str, Node] = {}
        self.open: set[str] = set()  # anchors whose node is still being composed
        self.sizes: dict[int, int] = {}
        self.expanded = 0
        self.nodes = 0
        self.path: list = []

    def single_node(self) -> Node | None:
        """The document's root node, None for an empty stream (``Composer.get_single_node``)."""
        try:
            self.get_event()  # stream start
            if self.check_event(StreamEndEvent):
                return None
            self.get_event()  # document start
            node = self.compose(None, 0)
            self.get_event()  # document end
            if not self.check_event(StreamEndEvent):
                raise yaml.composer.ComposerError("expected a single document in the stream", node.start_mark,
                                                  "but found another document", self.get_event().start_mark)
            return node
        finally:
            self.events.dispose()

    def key_path(self, index: Any) -> str | None:
        """``StrictLoader._key_path``."""
        parts = self.path + ([index.value if isinstance(index, ScalarNode) else index] if index is not None else [])
        return _dotted(parts)

    def compose(self, index: Any, depth: int) -> Node:
        """The node at ``index`` (a key node, a list position, None for a key) of nesting ``depth``."""
        event = self.get_event()
        anchor = event.anchor
        if type(event) is AliasEvent:
            if anchor in self.open:
                raise Rejected(f"the alias *{anchor} is inside the node it refers to (a recursive structure)",
                               event.start_mark, self.key_path(index))
            if anchor not in self.anchors:
                raise yaml.composer.ComposerError(None, None, f"found undefined alias {anchor!r}", event.start_mark)
            node = self.anchors[anchor]
            self.expanded += tree_size(node, self.sizes)
            if self.expanded > MAX_ALIAS_NODES:
                raise Rejected(
                    f"aliases expand to more than {MAX_ALIAS_NODES} nodes", event.start_mark, self.key_path(index),
                    hint="nested aliases multiply (a 'billion laughs'); write the values out",
                )
            return node
        if depth >= MAX_DEPTH:
            raise Rejected(f"nested more than {MAX_DEPTH} levels deep", event.start_mark, self.key_path(index))
        self.nodes += 1
        if self.nodes > MAX_NODES:
            raise Rejected(*too_many_nodes(event.start_mark, self.key_path(index)))
        if anchor is not None and anchor in self.anchors:
            raise yaml.composer.ComposerError(f"found duplicate anchor {anchor!r}; first occurrence",
                                              self.anchors[anchor].start_mark, "second occurrence", event.start_mark)
        tag = event.tag
        if type(event) is ScalarEvent:
            value = event.value
            if tag is None or tag == "!":
                if event.implicit[0]:
                    tag = self.plain_tags.get(value)
                    if tag is None:
                        tag = self.plain_tags[value] = self.resolve(ScalarNode, value, event.implicit)
                else:
                    tag = self.resolve(ScalarNode, value, event.implicit)
            # libyaml marks a plain scalar's style '', PyYAML None
            scalar = ScalarNode(tag, value, event.start_mark, event.end_mark, event.style or None)
            if anchor is not None:
                self.anchors[anchor] = scalar
            return scalar
        mapping = type(event) is MappingStartEvent
        kind, end = (MappingNode, MappingEndEvent) if mapping else (SequenceNode, SequenceEndEvent)
        if tag is None or tag == "!":
            tag = self.resolve(kind, None, event.implicit)
        collection = kind(tag, [], event.start_mark, None, flow_style=event.flow_style)
        if anchor is not None:
            self.anchors[anchor] = collection
            self.open.add(anchor)
        if index is not None:
            self.path.append(index.value if isinstance(index, ScalarNode) else index)
        items, compose, check_end, depth = collection.value, self.compose, self.check_event, depth + 1
        if not mapping:
            i = 0
            while not check_end(end):
                items.append(compose(i, depth))
                i += 1
        else:
            while not check_end(end):
                key = compose(None, depth)
                items.append((key, compose(key, depth)))
        collection.end_mark = self.get_event().end_mark
        if index is not None:
            self.path.pop()
        self.open.discard(anchor)
        return collection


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


def _build(node: Node, path: tuple, built: dict[int, Any]) -> Any:
    """The value of the tree at ``node``, checking its tags, keys and scalar values on the way (the
    first problem raised with its key path); an aliased node is built once, where it is defined."""
    value = built.get(id(node), _UNBUILT)
    if value is not _UNBUILT:
        return value
    kind = type(node)
    if node.tag not in _ALLOWED[kind]:
        if node.tag in _SCALAR_TAGS | {SEQ, MAP}:
            raise Rejected(f"the tag {tag_name(node.tag)} does not fit a {_shape(node)}", node.start_mark,
                           _dotted(path))
        raise Rejected(_tag_problem(node), node.start_mark, _dotted(path), hint=_TAG_HINT)
    if kind is ScalarNode:
        try:
            value = scalar_value(node.tag, node.value)
        except BadScalar as exc:
            raise Rejected(str(exc), node.start_mark, _dotted(path)) from None
    elif kind is SequenceNode:
        value = [_build(item, path + (i,), built) for i, item in enumerate(node.value)]
    else:
        problem = _key_problems(node)
        if problem:
            key_node, message, key = problem
            raise Rejected(message, key_node.start_mark, _dotted(path if key is None else path + (key,)))
        value = {key.value: _build(item, path + (key.value,), built) for key, item in node.value}
    built[id(node)] = value
    return value


_UNBUILT = object()
_ALLOWED = {ScalarNode: _SCALAR_TAGS, SequenceNode: {SEQ}, MappingNode: {MAP}}


def unshare(data: Any) -> Any:
    """A copy of loaded data (dicts, lists, scalars) in which no list or dict appears twice (aliases), so that
    changing one place changes only it: what an override may write into (``copy.deepcopy`` copies the same
    data 3x slower, keeping the aliases)."""
    if isinstance(data, dict):
        return {k: unshare(v) for k, v in data.items()}
    if isinstance(data, list):
        return [unshare(v) for v in data]
    return data


@contextlib.contextmanager
def gc_paused() -> Iterator[None]:
    """Python's cyclic garbage collector paused: reading a large file creates a few hundred thousand
    objects (nodes, marks, values, models), and collecting while they accumulate takes most of the time."""
    collecting = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if collecting:
            gc.enable()


def _compose(text: str) -> tuple[Node | None, Any]:
    """Compose, check and construct ``text``; raises PyYAML's errors (``Rejected`` for policy).

    Composed by ``FastComposer`` where libyaml is there, else (and for text with a byte-order mark,
    whose columns libyaml counts differently) by ``StrictLoader`` alone."""
    loader = StrictLoader(text)  # PyYAML's reader: refuses characters YAML does not allow
    try:
        if getattr(yaml, "__with_libyaml__", False) and "\ufeff" not in text:
            fast = FastComposer(text, loader)
            try:
                node = fast.single_node()
            except Rejected:
                raise
            except yaml.MarkedYAMLError as exc:
                mark = exc.problem_mark or exc.context_mark
                if mark is not None and mark.index > PURE_RERUN_CHARS:
                    raise
                node = loader.get_single_node()  # raises the same error, in PyYAML's words
            aliased = fast.expanded > 0
        else:
            node = loader.get_single_node()
            aliased = loader._expanded > 0
        if node is None:
            return None, None
        data = _build(node, (), {})
        return node, unshare(data) if aliased else data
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
        if isinstance(exc.character, int):
            problem = f"character #x{exc.character:04x} is not allowed in YAML"
    hint = None
    if "\\t" in problem or "\t" in problem:
        hint = "indent with spaces; YAML does not allow tabs there"
    elif (problem in ("mapping values are not allowed here", "could not find expected ':'")
          or problem.startswith("expected <block end>")):
        hint = "check the indentation of this line and the ones above it"
    return ScenarioError(file, f"not valid YAML: {problem}", line=line, column=column, hint=hint)


def _rejected_error(exc: Rejected, text: str, file: str) -> ScenarioError:
    line, column = _located(exc, text)
    return ScenarioError(file, exc.problem, line=line, column=column, key_path=exc.key_path, hint=exc.hint)


def load(text: str, file: str = "<string>") -> tuple[Node | None, Any]:
    """The composed node tree of ``text`` (None when empty) and its data; errors are ``ScenarioError``."""
    try:
        with gc_paused():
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


class StrictDumper(getattr(yaml, "CSafeDumper", yaml.SafeDumper)):  # type: ignore[misc]
    """``yaml.SafeDumper`` that also quotes text that YAML 1.2 would read as something else (``0o17``, ``1e3``).

    PyYAML quotes text by its YAML 1.1 rules only; with this dumper, text resolves to text under
    both YAML 1.1 and ``StrictLoader``, so dumped data loads back unchanged. It emits through libyaml
    where PyYAML has it (the same text, ten times faster: every run stores its scenario as YAML).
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


SECTIONS_KEPT = 256  # top-level entries whose YAML ``dump_sections`` remembers: a study's runs differ in a few
_sections: collections.OrderedDict[str, str] = collections.OrderedDict()  # repr of (key, value) -> its YAML


def dump_sections(data: dict[str, Any]) -> str:
    """``dump(data)`` of a mapping of JSON-mode values (text keys; dicts, lists, text, numbers, booleans, None, as
    pydantic's ``model_dump(mode="json")`` gives), each top-level entry dumped on its own and remembered by its
    ``repr`` (which tells such values apart: 1 from 1.0 and True, -0.0 from 0.0): block YAML emits a mapping's
    top-level entries one after another, so the text is the same, and a study's runs, whose scenarios differ in
    a section or two, each pay for those alone (a Case-2 scenario's ``dump``, PyYAML's Python representer,
    ~1.1-3 ms; its repr ~0.05 ms). An empty mapping is ``{}``, as ``dump`` writes it."""
    if not data:
        return dump(data)
    parts = []
    for key, value in data.items():
        memo = repr((key, value))
        text = _sections.get(memo)
        if text is None:
            text = _sections[memo] = dump({key: value})
            if len(_sections) > SECTIONS_KEPT:
                with contextlib.suppress(KeyError):  # another thread took the oldest out first
                    _sections.popitem(last=False)
        parts.append(text)
    return "".join(parts)
