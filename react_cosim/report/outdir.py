"""Result folders that are never destroyed by accident (CLI / sim process). Pure (standard library).

* A folder is written by one run at a time: ``lock(folder)`` holds an ``flock`` on
  ``<folder>/.lock``, which the kernel releases when the process ends, however it ends; a folder
  inside one that another process holds (a run's ``baseline_*``) is refused too, and ``prepare``
  touches nothing while another process holds the folder or one of its ``baseline_*`` folders.
* Without ``--out`` every run gets a new folder ``results/<scenario>/<YYYYmmdd-HHMMSS>/`` and
  ``results/<scenario>/latest`` points at the newest one.
* A folder that holds results is refused, unless the mode is ``overwrite`` (its results are
  removed first) or ``resume`` (the seeds already complete are kept; the run's configuration hash
  must equal the one recorded in ``run.json``).
* Temporary files of a run live in ``<folder>/.tmp`` and are removed when it ends.
"""
from __future__ import annotations

import csv
import datetime as dt
import errno
import fcntl
import json
import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

RESULT_FILES = ("episodes.csv", "timing.csv", "summary.json", "run.json")
MODES = ("new", "overwrite", "resume")


class OutputError(Exception):
    """A result folder cannot be used as asked (the message says why and what to do)."""


def default_folder(base: Path, name: str, now: dt.datetime | None = None) -> Path:
    """A new folder ``base/results/<name>/<YYYYmmdd-HHMMSS>`` (``-2``, ``-3``, ... if taken)."""
    stamp = (now or dt.datetime.now()).strftime("%Y%m%d-%H%M%S")
    parent = Path(base) / "results" / name
    folder, k = parent / stamp, 2
    while folder.exists():
        folder, k = parent / f"{stamp}-{k}", k + 1
    return folder


def point_latest(folder: Path) -> None:
    """Make ``<folder's parent>/latest`` a relative symlink to ``folder`` (atomically)."""
    link = folder.parent / "latest"
    tmp = folder.parent / f".latest.{os.getpid()}"
    try:
        if tmp.is_symlink() or tmp.exists():
            tmp.unlink()
        tmp.symlink_to(folder.name)
        os.replace(tmp, link)
    except OSError:
        pass  # a file system without symlinks: the dated folder is still there


_HELD: dict[str, "Lock"] = {}  # the folders this process holds, by real path


LOCK_TRIES = 50       # a lock found held is tried again this often before the folder counts as taken ...
LOCK_RETRY_S = 0.002  # ... this long apart: another process's ``busy`` probe holds it for an instant


def _flock_retrying(fd: int) -> None:
    """An exclusive, non-blocking flock on ``fd``, tried ``LOCK_TRIES`` times (OSError: still held)."""
    for attempt in range(LOCK_TRIES):
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return
        except OSError as exc:
            if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN) or attempt == LOCK_TRIES - 1:
                raise
            time.sleep(LOCK_RETRY_S)


class Lock:
    """An exclusive ``flock`` on ``<folder>/.lock`` (released on ``release()`` or process exit).
    Refused as well inside a folder that another process holds (a run's ``baseline_*`` folder
    while that run writes it)."""

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self._fd = None
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.folder / ".lock", os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o644)
        except OSError as exc:
            raise OutputError(f"{self.folder}: cannot use it as the output folder ({exc.strerror})") from None
        try:
            _flock_retrying(fd)
        except OSError as exc:
            os.close(fd)
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise OutputError(f"{self.folder}: another run is writing into this folder; wait for it to end "
                                  "or choose another --out") from None
            raise OutputError(f"{self.folder}: cannot lock it ({exc.strerror})") from None
        self._fd = fd
        for parent in self.folder.resolve().parents:
            if busy(parent):
                self.release()
                raise OutputError(f"{self.folder}: lies inside {parent}, which another run is writing into; wait "
                                  "for it to end or choose another --out")
        _HELD[os.path.realpath(self.folder)] = self

    def release(self) -> None:
        """Give the folder back."""
        if self._fd is not None:
            if _HELD.get(os.path.realpath(self.folder)) is self:
                del _HELD[os.path.realpath(self.folder)]
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None


def busy(folder: Path) -> bool:
    """True when another process holds ``folder``'s lock (a folder this process holds is not busy).
    The lock is probed: taken and given back at once (``Lock`` retries a lock it finds held for
    such an instant)."""
    path = Path(folder) / ".lock"
    if os.path.realpath(folder) in _HELD or not path.is_file():
        return False
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as exc:
        return exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES)
    finally:
        os.close(fd)  # closing the descriptor gives back a lock it got
    return False


def _refuse_busy(folder: Path) -> None:
    """OutputError when another process writes into ``folder`` or one of its ``baseline_*`` folders."""
    for f in (folder, *sorted(folder.glob("baseline_*"))):
        if busy(f):
            raise OutputError(f"{f}: another run is writing into this folder; wait for it to end or choose "
                              "another --out")


def holds_results(folder: Path) -> bool:
    """True when the folder holds result files of an earlier run (or a baseline subfolder)."""
    folder = Path(folder)
    return any((folder / f).exists() for f in RESULT_FILES) or any(folder.glob("baseline_*"))


STUDY_DB = "results.duckdb"  # a study's folder (study.db.DB_FILE): never a run's, even with --overwrite


def check_mode(folder: Path, mode: str) -> None:
    """Refuse a study's folder in any mode and a folder with results in mode ``new``; raise
    OutputError naming the options."""
    if mode not in MODES:
        raise ValueError(f"mode {mode}: expected one of {MODES}")
    if (Path(folder) / STUDY_DB).exists():
        raise OutputError(f"{folder}: holds a study's results ({STUDY_DB}), which a run would replace; "
                          "choose another --out")
    if mode == "new" and holds_results(folder):
        raise OutputError(f"{folder}: holds the results of an earlier run; pass --overwrite to start over, "
                          "--resume to finish it, or another --out")


@dataclass
class Kept:
    """What a resumed folder keeps: the seeds already complete and their CSV rows (as dicts)."""

    seeds: set[int] = field(default_factory=set)
    episodes: list[dict] = field(default_factory=list)
    timing: list[dict] = field(default_factory=list)


EPISODES_DIR = "episodes"  # per-seed outputs: SUMO's files, replay files, traces, videos


def prepare(folder: Path, mode: str, identity: dict, keep_subdirs: tuple[str, ...] = (), seeds: range | None = None,
            egos: int = 1) -> Kept:
    """Make ``folder`` ready for a run of configuration ``identity`` (``identity["config_hash"]``
    is compared on resume) and write its ``run.json``; return what is kept. Call it with the
    folder locked, once everything is validated and the session is up. ``overwrite`` removes the
    folder's results and its ``baseline_*`` subfolders except ``keep_subdirs`` (the baseline just
    written by the same run)."""
    folder = Path(folder)
    if mode not in MODES:
        raise ValueError(f"mode {mode}: expected one of {MODES}")
    _refuse_busy(folder)  # another run's baseline folder, or one it writes below this one: nothing touched
    if mode == "new" and any((folder / f).exists() for f in RESULT_FILES):
        check_mode(folder, mode)
    if mode == "new" and (folder / EPISODES_DIR).exists():
        raise OutputError(f"{folder}/{EPISODES_DIR}: exists in a folder without results (not written by a run); "
                          "move it away or use another --out")
    kept = Kept()
    if mode == "resume" and (folder / "run.json").exists():
        kept = _resumable(folder, identity, seeds, egos)
    elif mode == "resume" and holds_results(folder):
        raise OutputError(f"{folder}: holds results without a run.json (an older version's); cannot resume, "
                          "use --overwrite or another --out")
    elif mode == "overwrite":
        had_run = (folder / "run.json").exists()
        for f in RESULT_FILES:
            (folder / f).unlink(missing_ok=True)
        for sub in folder.glob("baseline_*"):
            if sub.name not in keep_subdirs and (sub / "run.json").exists():  # only a baseline a run wrote
                shutil.rmtree(sub, ignore_errors=True)
        if had_run:  # the episode folders of the run being overwritten
            shutil.rmtree(folder / EPISODES_DIR, ignore_errors=True)
    shutil.rmtree(folder / ".tmp", ignore_errors=True)
    folder.mkdir(parents=True, exist_ok=True)
    tmp = folder / "run.json.tmp"
    tmp.write_text(json.dumps(identity, indent=2, default=str) + "\n", encoding="utf-8")
    tmp.replace(folder / "run.json")
    return kept


def _resumable(folder: Path, identity: dict, seeds: range | None, egos: int) -> Kept:
    try:
        before = json.loads((folder / "run.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        raise OutputError(f"{folder}/run.json: unreadable; cannot resume this folder (use --overwrite)") from None
    if before.get("config_hash") != identity.get("config_hash"):
        raise OutputError(f"{folder}: --resume needs the same configuration (scenario after --set, planner options, "
                          f"model); this one differs (hash {str(identity.get('config_hash'))[:12]} != "
                          f"{str(before.get('config_hash'))[:12]}); use --overwrite or another --out")
    try:
        episodes = _rows(folder / "episodes.csv")
        by_seed: dict[int, list[dict]] = {}
        for r in episodes:
            by_seed.setdefault(int(r["seed"]), []).append(r)
        done = {s for s, rows in by_seed.items()
                if len(rows) == egos and all(r["status"] == "ok" for r in rows) and (seeds is None or s in seeds)}
        timing = [r for r in _rows(folder / "timing.csv") if int(r["seed"]) in done]
    except (TypeError, ValueError, KeyError, csv.Error):
        raise OutputError(f"{folder}/episodes.csv: damaged; cannot resume this folder (use --overwrite)") from None
    return Kept(done, [r for r in episodes if int(r["seed"]) in done], timing)


def _rows(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))
