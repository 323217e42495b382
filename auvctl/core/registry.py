"""A registry of named specs (controllers, vehicles): built-ins, plugins from an entry-point group,
and ``module:attribute`` references to a spec in an unpackaged local file.

Names are looked up in that order; an unknown name gets a did-you-mean suggestion. Plugins are
loaded on first need, and one that fails to load is reported, not fatal.

Trust: installed entry points are trusted (the user installed them). A ``module:attribute`` name
comes from a scenario, a sweep or a command line, and importing its module runs that module's code,
so it is refused unless plugins are allowed: ``AUVCTL_ALLOW_PLUGINS=1`` in the environment, which
the CLI's ``--allow-plugins`` and ``allow_plugins()`` set (processes started meanwhile, such as the
workers of a study, inherit it). The refusal comes before any import, and so does the syntax check
(``check_reference``), which never imports.

Conformance (gymnasium's way: ``make`` runs the environment checker): a registry given a ``check``
runs it on a spec the first time the spec is looked up (``get``), once per spec and process, and a
spec that fails it is refused with the check's reason (``NonConformingError``), before any run.
"""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager, redirect_stdout
from importlib.metadata import entry_points
from pathlib import Path
from typing import Generic, NamedTuple, Protocol, TypeVar

from auvctl.core.errors import AuvctlError, did_you_mean, shown

ALLOW_PLUGINS_ENV = "AUVCTL_ALLOW_PLUGINS"
OPT_IN = f"--allow-plugins, or {ALLOW_PLUGINS_ENV}=1 in the environment"


def is_reference(name: str) -> bool:
    """Whether ``name`` is a ``module:attribute`` reference (code to import), not a registered name."""
    return ":" in name


def plugins_allowed() -> bool:
    """Whether ``module:attribute`` references may be imported: ``AUVCTL_ALLOW_PLUGINS=1`` (exactly ``1``)."""
    return os.environ.get(ALLOW_PLUGINS_ENV) == "1"


@contextmanager
def allow_plugins() -> Iterator[None]:
    """Allow ``module:attribute`` references inside a ``with`` block: sets ``AUVCTL_ALLOW_PLUGINS=1``, so
    that processes started in the block (study workers) inherit the decision, and restores it afterwards."""
    before = os.environ.get(ALLOW_PLUGINS_ENV)
    os.environ[ALLOW_PLUGINS_ENV] = "1"
    try:
        yield
    finally:
        if before is None:
            del os.environ[ALLOW_PLUGINS_ENV]
        else:
            os.environ[ALLOW_PLUGINS_ENV] = before


class Named(Protocol):
    """What the registry needs of a spec: its name."""

    @property
    def name(self) -> str: ...


Spec = TypeVar("Spec", bound=Named)


class UnknownNameError(AuvctlError, KeyError):
    """No spec can be found under the requested name."""

    kind = "name"

    def __init__(self, name: str, known: list[str], detail: str | None = None) -> None:
        hint = did_you_mean(name, known)
        why = f" ({detail})" if detail else f" (registered: {', '.join(sorted(known))})"
        AuvctlError.__init__(self, f"unknown {self.kind} '{shown(name)}'{hint}{why}")


class PluginsNotAllowedError(UnknownNameError):
    """A ``module:attribute`` reference while plugins are not allowed: importing it would run its code."""

    def __init__(self, kind: str, ref: str) -> None:
        value = os.environ.get(ALLOW_PLUGINS_ENV)
        ignored = f"; {ALLOW_PLUGINS_ENV} is '{shown(value)}', only 1 allows" if value not in (None, "1") else ""
        module = ref.partition(":")[0]
        AuvctlError.__init__(
            self, f"{kind} '{shown(ref)}' is a module:attribute reference: importing it runs the code of module "
            f"'{shown(module)}', which needs an opt-in ({OPT_IN}{ignored}); nothing was imported",
        )


class ImportsRefusedError(UnknownNameError):
    """A ``module:attribute`` reference met inside ``no_imports`` (``auvctl validate``): never imported,
    opt-in or not, so what depends on its code is not checked here."""

    def __init__(self, kind: str, ref: str) -> None:
        AuvctlError.__init__(
            self, f"{kind} '{shown(ref)}' is a module:attribute reference; validate imports no code, even with "
            "the opt-in, so what depends on it (its gains, options and parameters, a tune's ranges) is checked "
            "when it runs; nothing was imported",
        )


_imports_refused: list[bool] = []  # non-empty inside ``no_imports``


@contextmanager
def no_imports() -> Iterator[None]:
    """Inside the block no ``module:attribute`` reference is imported, whatever the opt-in: a lookup that
    would import one is an ``ImportsRefusedError`` (the one guard of ``validate``: every file kind, option)."""
    _imports_refused.append(True)
    try:
        yield
    finally:
        _imports_refused.pop()


class NonConformingError(UnknownNameError):
    """A spec found under the name fails its conformance check (``Registry(check=...)``): it is not served."""

    def __init__(self, kind: str, name: str, source: str, reason: str) -> None:
        AuvctlError.__init__(
            self, f"{kind} '{shown(name)}' ({shown(source)}) fails its conformance check: {shown(reason, 500)}")


class Operations(NamedTuple, Generic[Spec]):
    """A registry's operations, which its kind's module binds to its own names in this order (``register``,
    ``temporary``, ``get_KIND``, ``check_KIND_reference``, ``KIND_source``, ``list_KINDs``, ``built_in_KINDs``,
    ``plugin_errors``): one binding for controllers and vehicles alike."""

    register: Callable[..., Spec]
    temporary: Callable[..., AbstractContextManager[None]]
    get: Callable[..., Spec]
    check_reference: Callable[[str], None]
    source: Callable[[str], str]
    all: Callable[[], list[Spec]]
    built_ins: Callable[[], list[str]]
    plugin_errors: Callable[[], dict[str, str]]


class Registry(Generic[Spec]):
    """Specs of one type by name; ``error`` is the ``UnknownNameError`` subclass raised for a miss; ``check``
    the conformance check run once per spec at its first lookup (raises on a spec that does not conform)."""

    def __init__(
        self, spec_type: type[Spec], entry_point_group: str, error: type[UnknownNameError],
        check: Callable[[Spec], None] | None = None,
    ) -> None:
        self.spec_type = spec_type
        self.group = entry_point_group
        self.error = error
        self.check = check
        self._checked: dict[int, tuple[Spec, str | None]] = {}  # id(spec) -> (spec, why it fails or None)
        self._specs: dict[str, Spec] = {}
        self._sources: dict[str, str] = {}  # name -> "built-in" or "entry point NAME = VALUE"
        self._references: dict[str, Spec] = {}  # module:attribute -> its spec, once imported
        self._plugin_errors: dict[str, str] = {}
        self._plugins_loaded = False

    def operations(self) -> Operations[Spec]:
        """Its operations, for its kind's module to bind under the kind's names (``Operations``)."""
        return Operations(self.register, self.temporary, self.get, self.check_reference, self.source, self.all,
                          self.built_ins, self.plugin_errors)

    def register(self, spec: Spec, *, replace: bool = False, source: str = "registered at run time") -> Spec:
        """Add ``spec`` under ``spec.name``; refuses to shadow a name unless ``replace``."""
        if not isinstance(spec, self.spec_type):
            raise TypeError(f"expected a {self.spec_type.__name__}, got {type(spec).__name__}")
        if is_reference(spec.name):
            raise ValueError(f"a {self.error.kind} name cannot contain ':' (it marks a module:attribute reference)")
        if spec.name in self._specs and not replace:
            taken = self._sources[spec.name]
            raise ValueError(f"a {self.error.kind} named '{spec.name}' is already registered ({taken})")
        self._specs[spec.name] = spec
        self._sources[spec.name] = source
        return spec

    @contextmanager
    def temporary(self, *specs: Spec, replace: bool = False, source: str = "registered temporarily") -> Iterator[None]:
        """Register ``specs`` for the duration of a ``with`` block (tests), then restore the registry
        exactly as it was, also when the block raises: names, sources, references, plugins loaded and their errors."""
        specs_before, sources_before, references_before = dict(self._specs), dict(self._sources), dict(self._references)
        errors_before, loaded_before = dict(self._plugin_errors), self._plugins_loaded
        try:
            for spec in specs:
                self.register(spec, replace=replace, source=source)
            yield
        finally:
            self._specs.clear()
            self._specs.update(specs_before)
            self._sources.clear()
            self._sources.update(sources_before)
            self._references.clear()
            self._references.update(references_before)
            self._plugin_errors.clear()
            self._plugin_errors.update(errors_before)
            self._plugins_loaded = loaded_before

    def _load_plugins(self) -> None:
        """Register every entry point of the group once; remember the ones that fail."""
        if self._plugins_loaded:
            return
        self._plugins_loaded = True
        for ep in entry_points(group=self.group):
            if ep.name in self._specs:
                self._plugin_errors[ep.name] = (
                    f"entry point {ep.name} = {ep.value}: ignored, the name is taken ({self._sources[ep.name]})"
                )
                continue
            try:
                with redirect_stdout(sys.stderr):  # a plugin printing on import must not corrupt --json output
                    spec: object = ep.load()
                if not isinstance(spec, self.spec_type):
                    raise TypeError(f"{ep.value} is a {type(spec).__name__}, not a {self.spec_type.__name__}")
                if spec.name != ep.name:
                    raise ValueError(f"its spec is named '{spec.name}', not '{ep.name}'")
                self.register(spec, source=f"entry point {ep.name} = {ep.value}")
            except Exception as exc:  # a broken plugin must not break the tool
                self._plugin_errors[ep.name] = f"entry point {ep.name} = {ep.value}: {type(exc).__name__}: {exc}"

    def check_reference(self, ref: str) -> None:
        """Check a ``module:attribute`` reference without importing anything: its syntax (dotted
        identifiers on both sides), then that plugins are allowed; a ``self.error`` if not."""
        module_name, _, attr = ref.partition(":")
        parts = [*module_name.split("."), *attr.split(".")]
        if not module_name or not attr or not all(part.isidentifier() for part in parts):
            raise self.error(ref, [], "a reference must look like module:attribute, each a dotted Python name")
        if not plugins_allowed():
            raise PluginsNotAllowedError(self.error.kind, ref)

    def _import_reference(self, ref: str, search_dir: Path | None) -> Spec:
        """Import ``module:attribute`` (looking in ``search_dir`` first) and return its spec; the module's
        prints go to stderr."""
        module_name, _, attr = ref.partition(":")
        added = search_dir is not None and str(search_dir) not in sys.path
        if added:
            sys.path.insert(0, str(search_dir))
        try:
            with redirect_stdout(sys.stderr):  # stdout carries --json output
                module = importlib.import_module(module_name)
        except Exception as exc:
            raise self.error(ref, [], f"cannot import module '{module_name}': {type(exc).__name__}: {exc}") from None
        finally:
            if added:
                sys.path.remove(str(search_dir))
        obj: object = module
        for part in attr.split("."):
            if not hasattr(obj, part):
                raise self.error(ref, [], f"module '{module_name}' has no attribute '{attr}'")
            obj = getattr(obj, part)
        if not isinstance(obj, self.spec_type):
            raise self.error(ref, [], f"'{ref}' is a {type(obj).__name__}, not a {self.spec_type.__name__}")
        return obj

    def get(self, name: str, search_dir: Path | None = None) -> Spec:
        """The spec for ``name``: a registered name, a plugin's, or a ``module:attribute`` reference.

        A reference is imported only while plugins are allowed (``check_reference``), looking in
        ``search_dir`` first (usually the scenario file's folder); it is then cached under its text,
        and served from there only while plugins are still allowed.
        """
        if is_reference(name):
            self.check_reference(name)
            if name not in self._references and _imports_refused:
                raise ImportsRefusedError(self.error.kind, name)
            if name not in self._references:
                self._references[name] = self._import_reference(name, search_dir)
            return self._conforming(name, self._references[name], name)
        if name not in self._specs:
            self._load_plugins()
        if name in self._specs:
            return self._conforming(name, self._specs[name], self._sources[name])
        detail = self._plugin_errors.get(name)
        raise self.error(name, list(self._specs), detail and f"failed to load: {detail}")

    def _conforming(self, name: str, spec: Spec, source: str) -> Spec:
        """``spec`` if it passes the registry's ``check``, run on its first lookup only (the verdict is kept
        with the spec, so a failing one is refused again at once); a ``NonConformingError`` with the reason."""
        if self.check is None:
            return spec
        if id(spec) not in self._checked:
            why = None
            try:
                with redirect_stdout(sys.stderr):  # stdout carries --json output
                    self.check(spec)
            except Exception as exc:  # a check's own error says why in ``reason``; anything else is named
                text = getattr(exc, "reason", None) or f"{type(exc).__name__}: {exc}"
                why = (str(text).strip().splitlines() or [""])[0]
            self._checked[id(spec)] = (spec, why)  # the spec kept alive, so its id is not reused
        why = self._checked[id(spec)][1]
        if why is not None:
            raise NonConformingError(self.error.kind, name, source, why)
        return spec

    def source(self, name: str) -> str:
        """Where the spec under ``name`` came from: built-in, an entry point, or the reference's text."""
        self.get(name)
        return name if is_reference(name) else self._sources[name]

    def all(self) -> list[Spec]:
        """All registered specs (plugins included; references excluded), sorted by name."""
        self._load_plugins()
        return [self._specs[k] for k in sorted(self._specs)]

    def in_order(self) -> list[Spec]:
        """``all()`` in registration order: the built-ins as registered, then the plugins as loaded (tables
        whose rows keep their definition order, metrics)."""
        self._load_plugins()
        return list(self._specs.values())

    def built_ins(self) -> list[str]:
        """The names registered as built-in, in registration order (no plugin loaded): a command's default set."""
        return [name for name, source in self._sources.items() if source == "built-in"]

    def plugin_errors(self) -> dict[str, str]:
        """Entry points that failed to load, with the reason."""
        self._load_plugins()
        return dict(self._plugin_errors)
