"""What an episode can leave in its folder ``DIR/episodes/<seed>/`` on request (sim process).

* SUMO's own outputs (``--sumo-output``): ``fcd.xml`` (SUMO's floating car data, as SUMO's tools
  and every SUMO user expect it; with ``fcd-csv`` also ``fcd.csv`` beside it, converted from it,
  comma-separated), ``tripinfo.csv`` and ``collisions.csv`` (SUMO writes CSV natively when the file
  name ends in ``.csv``, ``;``-separated), and ``ssm.xml`` (surrogate safety measures of the egos:
  time to collision and post-encroachment time; XML only);
* replay files (``--keep-replay``): the route file SUMO ran (``episode.rou.xml``), the commands
  the sim gave each ego (``commands.csv``) and a ``replay.sumocfg`` for looking at the traffic in
  sumo-gui (``react-cosim replay`` reruns the episode itself, wrecks and egos included);
* a per-step trace (``--trace``): ``trace.csv.gz``, one row per ego and step.

Outputs change nothing in ``episodes.csv``: SUMO's devices and files do not steer vehicles, and
the command log only copies commands. Standard library only.
"""
from __future__ import annotations

import csv
import gzip
import io
import math
import os
import stat
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

SUMO_OUTPUTS = ("fcd", "fcd-csv", "ssm", "tripinfo", "collisions")
VIDEO_FORMATS = ("mp4", "gif")
SSM_MEASURES = "TTC PET DRAC"
COMMAND_FIELDS = ("step", "ego_id", "command", "arg0", "arg1")
COMMANDS = ("set_speed", "change_lane")
MAX_COMMAND_SPEED_MPS = 100.0  # above any road vehicle's (the egos' vType: 50 m/s); SUMO loses a faster one
MAX_REPLAY_FILE_BYTES = 1 << 30  # a kept file larger than this is no file a run wrote
TRACE_FIELDS = ("t_s", "ego_id", "x_m", "y_m", "speed_mps", "accel_mps2", "lane_id", "route_pos_m",
                "leader_id", "leader_gap_m", "hazard_id", "hazard_ahead_m", "hazard_clearance_m",
                "alerts_received", "alerts_accepted_total", "alerts_rejected_new", "hazards_known",
                "react_active", "react_queries_total", "rtf_clipped", "residuals_dxy", "planner_latency_s",
                "v_cmd_mps", "lane_change_to")


@dataclass(frozen=True)
class OutputOptions:
    """Which episode outputs a run writes (all off by default)."""

    sumo: tuple[str, ...] = ()
    keep_replay: bool = False
    trace: bool = False
    video: str | None = None  # "mp4" or "gif": each ego's BEV video (written by the ego)

    def any(self) -> bool:
        """Whether an episode folder is needed at all."""
        return bool(self.sumo or self.keep_replay or self.trace or self.video)


def parse_sumo_outputs(text: str) -> tuple[str, ...]:
    """``fcd,ssm,...`` -> the names in SUMO_OUTPUTS order; ValueError naming an unknown one."""
    names = [n.strip() for n in text.split(",") if n.strip()]
    bad = [n for n in names if n not in SUMO_OUTPUTS]
    if bad or not names:
        raise ValueError(f"--sumo-output {text!r}: expected a comma-separated list of {', '.join(SUMO_OUTPUTS)}")
    if "fcd-csv" in names:  # the CSV is converted from SUMO's fcd.xml
        names.append("fcd")
    return tuple(n for n in SUMO_OUTPUTS if n in names)


def episode_folder(run_dir: Path, seed: int) -> Path:
    """``run_dir/episodes/<seed>``."""
    return Path(run_dir) / "episodes" / str(int(seed))


def sumo_output_options(folder: Path, names: tuple[str, ...], ego_ids: list[str]) -> list[str]:
    """SUMO command-line options writing the requested outputs into ``folder``."""
    opts: list[str] = []
    if "fcd" in names:
        opts += ["--fcd-output", str(folder / "fcd.xml")]
    if "tripinfo" in names:
        opts += ["--tripinfo-output", str(folder / "tripinfo.csv"), "--tripinfo-output.write-unfinished", "true"]
    if "collisions" in names:
        opts += ["--collision-output", str(folder / "collisions.csv")]
    if "ssm" in names and ego_ids:
        opts += ["--device.ssm.explicit", ",".join(ego_ids), "--device.ssm.measures", SSM_MEASURES,
                 "--device.ssm.file", str(folder / "ssm.xml")]
    return opts


FCD_ELEMENTS = ("vehicle", "person", "container")


def finish_sumo_outputs(folder: Path, names: tuple[str, ...]) -> None:
    """After SUMO has closed its files: with ``fcd-csv``, ``fcd.csv`` beside ``fcd.xml`` (OSError,
    or ValueError for an ``fcd.xml`` that does not parse)."""
    if "fcd-csv" in names and (Path(folder) / "fcd.xml").is_file():
        try:
            fcd_xml_to_csv(Path(folder) / "fcd.xml", Path(folder) / "fcd.csv")
        except ET.ParseError as exc:
            raise ValueError(f"{Path(folder) / 'fcd.xml'}: {exc}") from None


def fcd_xml_to_csv(xml_path: Path, csv_path: Path) -> int:
    """SUMO's ``fcd.xml`` as a comma-separated CSV, one row per road user and time step; columns
    named as SUMO's ``xml2csv.py`` names them (``timestep_time``, ``vehicle_id``, ``vehicle_x``,
    ``vehicle_speed``, ... and ``person_*`` for persons), in order of first appearance; written
    through a temporary file. Returns the number of rows."""
    columns: dict[str, None] = {"timestep_time": None}
    for _, el in ET.iterparse(xml_path):  # first pass: the columns
        if el.tag in FCD_ELEMENTS:
            columns.update((f"{el.tag}_{k}", None) for k in el.attrib)
        if el.tag == "timestep":
            el.clear()
    tmp = csv_path.with_name(csv_path.name + ".tmp")
    rows = 0
    with open(tmp, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=list(columns), restval="")
        w.writeheader()
        for _, el in ET.iterparse(xml_path, events=("end",)):
            if el.tag != "timestep":
                continue
            t = el.get("time", "")
            for child in el:
                if child.tag in FCD_ELEMENTS:
                    w.writerow({"timestep_time": t, **{f"{child.tag}_{k}": v for k, v in child.attrib.items()}})
                    rows += 1
            el.clear()
    tmp.replace(csv_path)
    return rows


class CommandLog:
    """The commands the sim gives the egos, by step (``commands.csv``; floats written exactly)."""

    def __init__(self) -> None:
        self.rows: list[tuple] = []

    def add(self, step: int, ego_id: str, command: str, arg0, arg1="") -> None:
        """One command: ``set_speed`` (arg0 speed m/s) or ``change_lane`` (arg0 lane index, arg1 duration s)."""
        self.rows.append((step, ego_id, command, arg0, arg1))

    def write(self, path: Path) -> None:
        """Write the log as CSV (``repr`` keeps every float exact), through a temporary file."""
        tmp = path.with_name(path.name + ".tmp")
        with open(tmp, "w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(COMMAND_FIELDS)
            for step, ego, cmd, a0, a1 in self.rows:
                w.writerow((step, ego, cmd, repr(a0) if isinstance(a0, float) else a0, repr(a1) if isinstance(a1, float) else a1))
        tmp.replace(path)


class ReplayError(ValueError):
    """A replay file is missing or does not parse (the message names the file and the line)."""


def open_regular(path: Path, hint: str = "", max_bytes: int = MAX_REPLAY_FILE_BYTES):
    """``path`` opened for reading as bytes, if it is a regular file of at most ``max_bytes``; else
    ReplayError naming it (a FIFO or a device is refused without blocking on it or reading it)."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise ReplayError(f"{path}: {exc.strerror or exc}{hint}") from None
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        os.close(fd)
        raise ReplayError(f"{path}: not a regular file (a replay reads only the files a run wrote)")
    if st.st_size > max_bytes:
        os.close(fd)
        raise ReplayError(f"{path}: {st.st_size} bytes, more than the {max_bytes} a run's file can have")
    return os.fdopen(fd, "rb")


def read_text(path: Path, hint: str = "") -> str:
    """A kept file's text (regular files only, UTF-8): ReplayError naming the file otherwise."""
    with open_regular(path, hint) as f:
        data = f.read()
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise ReplayError(f"{path}: not a UTF-8 text file") from None


def read_commands(path: Path, ego_ids: set[str] | None = None) -> dict[int, list[tuple]]:
    """``commands.csv`` -> per step the ``(ego_id, command, args)`` in the order they were given.
    Every value is checked (steps >= 0, the scenario's egos, finite speeds from 0 to
    MAX_COMMAND_SPEED_MPS, lane indices >= 0, durations > 0), and the file must be a regular file:
    ReplayError names the file and the line."""
    out: dict[int, list[tuple]] = {}
    try:
        with open_regular(path, " (was the run made with --keep-replay?)") as raw, \
                io.TextIOWrapper(raw, encoding="utf-8", newline="") as f:
            reader = csv.DictReader(f)
            if tuple(reader.fieldnames or ()) != COMMAND_FIELDS:
                raise ReplayError(f"{path}: expected the columns {','.join(COMMAND_FIELDS)}")
            for n, row in enumerate(reader, start=2):
                step, ego, args = _command(row, ego_ids, f"{path}, line {n}")
                out.setdefault(step, []).append((ego, row["command"], args))
    except OSError as exc:
        raise ReplayError(f"{path}: {exc.strerror or exc} (was the run made with --keep-replay?)") from None
    except (UnicodeDecodeError, csv.Error) as exc:
        raise ReplayError(f"{path}: not a readable commands.csv ({exc})") from None
    return out


def _command(row: dict, ego_ids: set[str] | None, where: str) -> tuple[int, str, tuple]:
    try:
        step, cmd, ego = int(row["step"]), row["command"], row["ego_id"]
        if step < 0:
            raise ValueError(f"step {step} < 0")
        if ego_ids is not None and ego not in ego_ids:
            raise ValueError(f"ego {ego!r} is not an ego of the scenario")
        if cmd == "set_speed":
            v = float(row["arg0"])
            if not math.isfinite(v) or not 0 <= v <= MAX_COMMAND_SPEED_MPS:
                raise ValueError(f"speed {row['arg0']!r}: expected a finite number from 0 to {MAX_COMMAND_SPEED_MPS:g} m/s")
            return step, ego, (v,)
        if cmd == "change_lane":
            lane, dur = int(row["arg0"]), float(row["arg1"])
            if lane < 0 or not math.isfinite(dur) or dur <= 0:
                raise ValueError(f"lane {lane}, duration {row['arg1']!r}: expected a lane index >= 0 and a duration > 0")
            return step, ego, (lane, dur)
        raise ValueError(f"command {cmd!r}: expected one of {', '.join(COMMANDS)}")
    except (TypeError, ValueError, KeyError) as exc:
        raise ReplayError(f"{where}: {exc}") from None


class RecordedCommands:
    """A kept ``commands.csv`` handed out step by step in a replay, checked against what the replay
    drives.

    The run gave every ego on the road exactly one speed command each step, from its departure to
    its end (and a lane change only beside one), so the log must hold, per ego, one ``set_speed``
    at every step of one unbroken span: ReplayError (naming the file and step) otherwise, and for
    an ego the replay drives that the log never names. Where the replay drives an ego outside its
    span, or not at a step of it, the replay has left the run's course: ``diverged`` records the
    first such step per ego, and the replay then cannot match the record."""

    def __init__(self, by_step: dict[int, list[tuple]], path: Path):
        self.by_step, self.path = by_step, Path(path)
        self.spans = self._spans()
        self.seen: dict[str, set[int]] = {}
        self.diverged: dict[str, int] = {}

    def _spans(self) -> dict[str, range]:
        speeds: dict[str, list[int]] = {}
        for step in sorted(self.by_step):
            for ego, cmd, _ in self.by_step[step]:
                if cmd == "set_speed":
                    speeds.setdefault(ego, []).append(step)
        spans = {e: range(steps[0], steps[-1] + 1) for e, steps in speeds.items()}
        for e, steps in speeds.items():
            if steps != list(spans[e]):
                a = next(a for a, b in zip(steps, steps[1:]) if b != a + 1)
                k, what = (a, "a second") if a in steps[steps.index(a) + 1:] else (a + 1, "no")
                raise ReplayError(f"{self.path}: step {k} has {what} speed command for {e}, where the run gave exactly one "
                                  "each step: the log is incomplete or was edited")
        for step, cmds in self.by_step.items():
            for ego, cmd, _ in cmds:
                if cmd != "set_speed" and step not in spans.get(ego, ()):
                    raise ReplayError(f"{self.path}: step {step} has a {cmd} for {ego} without its speed command: "
                                      "the log was edited")
        return spans

    def for_step(self, step: int, driven: set[str]) -> list[tuple]:
        """The ``(ego_id, command, args)`` of ``step`` for the egos the replay drives at it (``driven``)."""
        for e in sorted(driven):
            if e not in self.spans:
                raise ReplayError(f"{self.path}: holds no command for {e}, which the run drove from step {step} on "
                                  "(the run gave it one every step): the log is incomplete or was edited")
            if step not in self.spans[e]:
                self.diverged.setdefault(e, step)
            self.seen.setdefault(e, set()).add(step)
        for e, span in self.spans.items():
            if step in span and e not in driven:
                self.diverged.setdefault(e, step)
        return [c for c in self.by_step.get(step, []) if c[0] in driven]

    def finish(self) -> dict[str, int]:
        """After the replay: ``diverged``, with the egos whose span the replay did not reach to its end."""
        for e, span in self.spans.items():
            missed = [k for k in span if k not in self.seen.get(e, ())]
            if missed:
                self.diverged.setdefault(e, missed[0])
        return self.diverged


class TraceWriter:
    """Rows of ``trace.csv.gz`` (TRACE_FIELDS), kept in memory and written once at the end."""

    def __init__(self) -> None:
        self._buf = io.StringIO()
        self._w = csv.writer(self._buf)
        self._w.writerow(TRACE_FIELDS)
        self.rows = 0

    def add(self, row: dict) -> None:
        """One ego's row of one step (missing fields are empty)."""
        self._w.writerow(["" if row.get(k) is None else row[k] for k in TRACE_FIELDS])
        self.rows += 1

    def write(self, path: Path) -> None:
        """Write the gzip-compressed CSV (through a temporary file, so a reader never sees half of it)."""
        tmp = path.with_name(path.name + ".tmp")
        with gzip.open(tmp, "wt", encoding="utf-8", newline="", compresslevel=6) as f:
            f.write(self._buf.getvalue())
        tmp.replace(path)
