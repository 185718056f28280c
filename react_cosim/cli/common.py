"""Helpers shared by the sub-commands: one-line errors, loading a scenario, TLS files."""
from __future__ import annotations

import argparse
import sys

from react_cosim.scenario import packaged

EXIT_USAGE = 2


def _fail(msg: str) -> int:
    print(f"error: {msg}", file=sys.stderr)
    return EXIT_USAGE


def _load(path: str, overrides: list[str] | None = None):
    from react_cosim.scenario import ScenarioError, load  # noqa: PLC0415

    try:
        return load(packaged.resolve(path), overrides), None
    except ScenarioError as exc:
        hint = packaged.name_hint(path) if exc.problems == ["file not found"] else None
        return None, f"{exc}; {hint}" if hint else str(exc)


def _tls(args: argparse.Namespace):
    """(TlsFiles or None, problem)."""
    from react_cosim.wire.endpoints import TlsFiles  # noqa: PLC0415

    given = [args.tls_ca, args.tls_cert, args.tls_key]
    if not any(given):
        return None, None
    if not all(given):
        return None, "--tls-ca, --tls-cert and --tls-key go together"
    try:
        return TlsFiles(*given).check(), None
    except ValueError as exc:
        return None, str(exc)


def planner_arg(value: str) -> str:
    """An argparse ``type`` for ``--planner`` and ``--baseline``: a built-in planner, a registered
    plug-in (entry point) or a plug-in's ``module:factory`` (its factory is loaded later, by the
    process that drives the ego)."""
    from react_cosim.scenario import plugins  # noqa: PLC0415
    from react_cosim.scenario.settings import planner_names  # noqa: PLC0415

    if value in planner_names() or plugins.is_reference(value):
        return value
    raise argparse.ArgumentTypeError(f"invalid choice: {value!r} (choose from {', '.join(planner_names())}, "
                                     "or a plug-in's module:factory)")


def plugins_help() -> str:
    """The plug-ins found (name, distribution, version) and those refused, for ``--help`` (argparse's %% escaped)."""
    from react_cosim.scenario import plugins  # noqa: PLC0415
    from react_cosim.scenario.settings import PLANNERS  # noqa: PLC0415

    return plugins.help_text(PLANNERS).replace("%", "%%")
