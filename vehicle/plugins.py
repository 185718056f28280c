"""Planner plug-ins in the ego role: load a user's factory, check what it builds, guard its answers.

A plug-in is named by a registered entry point (group ``react_cosim.planners``, found by
``react_cosim.scenario.plugins``) or by a ``module:factory`` reference. Its factory is imported
here, in the process that drives the ego (a spawned ego, a study worker, or the sim's process with
``--in-process``): only the name travels. The factory is called with the ego's ``PlannerSettings``
and returns an object with the ``Backend`` protocol of ``react_cosim.vehicle.planners``.

A factory that cannot be imported, is not callable, raises, or builds an object without the
protocol is a ``PluginError`` naming the plug-in (the episode fails before it starts, in one
line). An answer that is not M finite ``(dx, dy)`` pairs (m), or a ``residuals`` call that raises,
counts as a format failure and keeps the nominal plan: a plug-in never ends an episode.
"""
from __future__ import annotations

import hashlib
import importlib
import math
import sys
from importlib import metadata
from pathlib import Path
from typing import Any, Callable

from react_cosim.scenario import plugins
from react_cosim.scenario.settings import PLANNERS, PlannerSettings


class PluginError(ValueError):
    """A planner plug-in cannot be used (the message names it and says why)."""


def _where(name: str) -> str:
    """How the messages name plug-in ``name``: its reference, or its entry point and distribution."""
    ep = plugins.discover(PLANNERS).get(name)
    return f"planner plug-in '{name}'" + (f" ({ep.value}, from {ep.distribution} {ep.version})" if ep else "")


def reference(name: str) -> str:
    """The ``module:factory`` that plug-in ``name`` points at (PluginError for an unknown name)."""
    if plugins.is_reference(name):
        return name
    found = plugins.discover(PLANNERS)
    ep = found.get(name)
    if ep is None:
        refused = [p for p in found.problems if f"'{name}'" in p]
        raise PluginError(refused[0] if refused else
                          f"planner '{name}': not a built-in planner ({', '.join(PLANNERS)}), not a registered "
                          f"plug-in ({', '.join(found.names()) or 'none found'}) and not a module:factory reference")
    return ep.value.replace(" ", "")


def load_factory(name: str) -> Callable[[PlannerSettings], Any]:
    """Import the factory of plug-in ``name`` (its module is imported: the user's code runs)."""
    module_name, attr = plugins.split_reference(reference(name))
    try:
        obj: Any = importlib.import_module(module_name)
    except Exception as exc:  # ImportError, or whatever the module raises while it is imported
        raise PluginError(f"{_where(name)}: cannot import module '{module_name}': {type(exc).__name__}: "
                          f"{_short(exc)} (install it, or put its folder on PYTHONPATH, in every process that "
                          "drives an ego: spawned egos and study workers import it themselves)") from None
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise PluginError(f"{_where(name)}: module '{module_name}' has no attribute '{attr}'") from None
    if not callable(obj):
        raise PluginError(f"{_where(name)}: '{attr}' of module '{module_name}' is not callable (expected a factory "
                          "taking the PlannerSettings)")
    return obj


def _short(exc: BaseException) -> str:
    return " ".join(str(exc).split())[:300] or type(exc).__name__


def make_backend(settings: PlannerSettings, m_residuals: int) -> "GuardedBackend":
    """The plug-in's backend for these settings, checked and guarded (PluginError naming the plug-in)."""
    factory = load_factory(settings.name)
    try:
        backend = factory(settings)
    except Exception as exc:
        raise PluginError(f"{_where(settings.name)}: its factory raised {type(exc).__name__}: {_short(exc)}") from None
    problem = protocol_problem(backend)
    if problem:
        raise PluginError(f"{_where(settings.name)}: its factory returned {type(backend).__name__}, not a planner "
                          f"backend: {problem} (see docs/planners.md)")
    return GuardedBackend(backend, settings.name, m_residuals)


def protocol_problem(obj: Any) -> str | None:
    """What ``obj`` lacks of the ``Backend`` protocol, or None: a callable ``residuals``, a finite
    ``latency_s`` >= 0 (s), a boolean ``needs_bev`` and an integer ``format_failures`` >= 0."""
    if obj is None:
        return "None"
    if not callable(getattr(obj, "residuals", None)):
        return "no residuals(ctx, state) method"
    lat = getattr(obj, "latency_s", None)
    if isinstance(lat, bool) or not isinstance(lat, (int, float)) or not math.isfinite(lat) or lat < 0:
        return f"latency_s must be a finite number of seconds >= 0, got {lat!r}"
    if not isinstance(getattr(obj, "needs_bev", None), bool):
        return f"needs_bev must be true or false, got {getattr(obj, 'needs_bev', None)!r}"
    ff = getattr(obj, "format_failures", None)
    if isinstance(ff, bool) or not isinstance(ff, int) or ff < 0:
        return f"format_failures must be an integer >= 0, got {ff!r}"
    return None


def residuals_problem(out: Any, m: int) -> tuple[list[tuple[float, float]] | None, str | None]:
    """``(rows, None)`` when ``out`` is ``m`` pairs of finite numbers (m, ego frame), else ``(None, problem)``."""
    try:
        rows = [(float(dx), float(dy)) for dx, dy in out]
    except (TypeError, ValueError) as exc:
        return None, f"expected {m} (dx, dy) pairs of numbers, got {type(out).__name__} ({_short(exc)})"
    if len(rows) != m:
        return None, f"expected {m} (dx, dy) pairs, got {len(rows)}"
    if not all(math.isfinite(v) for row in rows for v in row):
        return None, "residuals must be finite numbers (NaN or infinity given)"
    return rows, None


class GuardedBackend:
    """A plug-in's backend as the agent calls it: its answers checked (``residuals_problem``); a
    bad answer, or a ``residuals`` call that raises, keeps the nominal plan (None) and counts as a
    format failure (the first one is told on stderr). Other attributes are the plug-in's."""

    def __init__(self, inner: Any, name: str, m_residuals: int) -> None:
        self.inner = inner
        self.name = name
        self.m = int(m_residuals)
        self.latency_s = float(inner.latency_s)
        self.needs_bev = bool(inner.needs_bev)
        self.rejected = 0  # answers refused here (the plug-in counts its own in format_failures)
        self.format_failures = int(inner.format_failures)  # the plug-in's own count and those refused here

    def residuals(self, ctx: Any, state: Any) -> list[tuple[float, float]] | None:
        """The plug-in's residuals when well formed, else None (the nominal plan)."""
        rows: list[tuple[float, float]] | None = None
        problem: str | None = None
        try:
            out = self.inner.residuals(ctx, state)
        except Exception as exc:
            problem = f"residuals raised {type(exc).__name__}: {_short(exc)}"
        else:
            if out is not None:
                rows, problem = residuals_problem(out, self.m)
        if problem is not None:
            self._refuse(problem)
        own = getattr(self.inner, "format_failures", 0)
        self.format_failures = (own if isinstance(own, int) and not isinstance(own, bool) else 0) + self.rejected
        return rows

    def _refuse(self, problem: str) -> None:
        if self.rejected == 0:
            print(f"planner plug-in '{self.name}': answer not used ({problem}); the nominal plan is kept, and every "
                  "such answer counts as a format failure", file=sys.stderr, flush=True)
        self.rejected += 1

    def __getattr__(self, attr: str) -> Any:
        if attr == "inner":
            raise AttributeError(attr)
        return getattr(self.inner, attr)


def version(name: str) -> str:
    """What identifies the code of plug-in ``name`` (for the configuration hash): ``value from
    distribution version`` for an entry point; for a ``module:factory`` reference the distribution
    that owns the module's file if any, else the module's ``__version__``, else the SHA-256 of its
    source file. Imports the module (PluginError when it cannot)."""
    ref = reference(name)
    ep = plugins.discover(PLANNERS).get(name)
    load_factory(name)  # refuse a missing factory here, before any episode
    module = sys.modules[plugins.split_reference(ref)[0]]
    sources = _sources_sha256(module)
    if ep is not None:
        return f"{ep.value} from {ep.distribution} {ep.version}, sources {sources}"
    owner = _owning_distribution(module)
    if owner:
        return f"{ref} from {owner}, sources {sources}"
    v = getattr(module, "__version__", None)
    if isinstance(v, str) and v:
        return f"{ref} __version__ {v}, sources {sources}"
    return f"{ref} sources {sources}"


def _sources_sha256(module: Any) -> str:
    """SHA-256 over the ``.py`` files of the module's top-level package (relative path and bytes,
    in path order), so an edit anywhere in it (an editable install keeps its version) changes
    the hash; ``none`` when it has no source files."""
    top = sys.modules.get(module.__name__.split(".")[0], module)
    where = [Path(p) for p in getattr(top, "__path__", ())] or \
        ([Path(top.__file__)] if getattr(top, "__file__", None) else [])
    files = sorted({f for w in where for f in ([w] if w.is_file() else w.rglob("*.py")) if f.is_file()})
    if not files:
        return "none"
    digest = hashlib.sha256()
    for f in files:
        rel = f.name if len(where) == 1 and where[0].is_file() else str(f.relative_to(next(w for w in where if w in f.parents)))
        digest.update(rel.encode() + b"\0" + f.read_bytes() + b"\0")
    return digest.hexdigest()


def _owning_distribution(module: Any) -> str | None:
    """``name version`` of the installed distribution whose files include the module's file, or None."""
    source = getattr(module, "__file__", None)
    if not source:
        return None
    target = Path(source).resolve()
    top = module.__name__.split(".")[0]
    for dist_name in metadata.packages_distributions().get(top, []):
        try:
            dist = metadata.distribution(dist_name)
        except metadata.PackageNotFoundError:
            continue
        for f in dist.files or ():
            try:
                if Path(str(dist.locate_file(f))).resolve() == target:
                    return f"{dist.metadata['Name']} {dist.version}"
            except OSError:
                continue
    return None
