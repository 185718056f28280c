"""SUMO's own tools from the eclipse-sumo wheel (``sumo.SUMO_HOME``): where they are, the
environment they run in (``SUMO_HOME`` and the wheel's PROJ database, so that projections work
without a system PROJ), and seeded background demand from ``randomTrips.py`` routed by
``duarouter`` (which randomTrips runs itself).
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from xml.etree import ElementTree as ET

TOOL_TIMEOUT_S = 600


class ToolError(RuntimeError):
    """A SUMO tool failed or is missing (one line: which and why)."""


def sumo_home() -> Path:
    """The SUMO installation of the eclipse-sumo wheel."""
    import sumo  # noqa: PLC0415 - the eclipse-sumo wheel's package (binaries and data)

    return Path(sumo.SUMO_HOME)


def tool_env() -> dict[str, str]:
    """The environment for a SUMO tool: ``SUMO_HOME`` and, when the wheel has one, its PROJ database."""
    home = sumo_home()
    env = {**os.environ, "SUMO_HOME": str(home)}
    proj = home / "data" / "proj"
    if proj.is_dir():  # the wheel's PROJ database matches its tools (a system one may not)
        env["PROJ_DATA"] = str(proj)
        env["PROJ_LIB"] = str(proj)
    return env


def _run(cmd: list[str], name: str) -> str:
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=TOOL_TIMEOUT_S, env=tool_env())
    except subprocess.TimeoutExpired:
        raise ToolError(f"{name} took longer than {TOOL_TIMEOUT_S} s") from None
    if done.returncode != 0:
        lines = [ln for ln in (done.stderr + done.stdout).splitlines() if "rror" in ln] or done.stderr.splitlines()
        raise ToolError(f"{name} failed (exit {done.returncode}): {' | '.join(lines[-3:])[:400]}")
    return done.stdout + done.stderr


def run_tool(name: str, args: list[str]) -> str:
    """Run a SUMO binary (``netconvert``, ``polyconvert``, ``duarouter``, ...) of the wheel; its
    output, or ToolError with the tool's last error lines."""
    exe = sumo_home() / "bin" / name
    if not exe.is_file():
        raise ToolError(f"{exe}: not found (is the eclipse-sumo package installed?)")
    return _run([str(exe), *args], name)


def random_trips(net_file: Path, out_dir: Path, *, seed: int, vehicles_per_hour: float, begin_s: float,
                 end_s: float, min_distance_m: float, fringe_factor: float, prefix: str) -> list[tuple[str, float, list[str]]]:
    """Background trips drawn by SUMO's ``randomTrips.py`` with ``--seed seed`` (departures at
    random times in ``begin_s..end_s``, ``vehicles_per_hour`` on average, origin and destination at
    least ``min_distance_m`` apart, ``fringe_factor`` times likelier to start and end at the
    network's fringe, passenger cars only) and routed by ``duarouter``: ``(vehicle id, departure
    s, route edges)`` in departure order. The same arguments give the same trips."""
    script = sumo_home() / "tools" / "randomTrips.py"
    if not script.is_file():
        raise ToolError(f"{script}: not found (is the eclipse-sumo package installed?)")
    trips, routes = out_dir / f"{prefix}trips.xml", out_dir / f"{prefix}rou.xml"
    _run([sys.executable, str(script), "-n", str(net_file), "-o", str(trips), "-r", str(routes), "--seed", str(int(seed)),
          "--insertion-rate", repr(float(vehicles_per_hour)), "-b", repr(float(begin_s)), "-e", repr(float(end_s)),
          "--random-depart", "--fringe-factor", repr(float(fringe_factor)), "--min-distance", repr(float(min_distance_m)),
          "--prefix", prefix, "--vehicle-class", "passenger", "--validate"],
         "randomTrips.py")
    out = []
    for v in ET.parse(routes).getroot().iter("vehicle"):
        route = v.find("route")
        if route is not None and route.get("edges"):
            out.append((v.get("id", ""), float(v.get("depart", "0")), route.get("edges", "").split()))
    out.sort(key=lambda t: (t[1], t[0]))
    return out
