"""``--gui`` fails fast: a display that is unset, malformed or served by nothing ends in one line
before sumo-gui is started (no traceback); a display that accepts connections but is no X server
ends in one line once sumo-gui gives up, after a bounded number of attempts (``GUI_CONNECT_RETRIES``,
not TraCI's default of 60). No test here times itself: at load 10 any wall-time bound is noise;
sumo-gui's starts are counted through ``GUISIM_BINARY``, a wrapper that logs each start."""
import os
import socket
import stat
import subprocess
import sys
import threading

import pytest
from conftest import ROOT

from react_cosim.sim.adapter import GUI_CONNECT_RETRIES
from react_cosim.sim.display import display_problem

NAME = "intersection_crash_just_past_t_junction_exit"


def _free_display() -> int:
    """An X display number with no local socket and no TCP listener."""
    for n in range(90, 200):
        if not os.path.exists(f"/tmp/.X11-unix/X{n}") and display_problem(f":{n}") is not None:
            return n
    raise RuntimeError("no free display number")


def _counting_gui(tmp_path) -> tuple[str, object]:
    """(path of a sumo-gui wrapper that appends one line to a log per start, the log's path)."""
    import sumolib

    log = tmp_path / "gui_starts.log"
    wrapper = tmp_path / "sumo-gui-counting"
    wrapper.write_text(f"#!/bin/sh\necho start >> '{log}'\nexec '{sumolib.checkBinary('sumo-gui')}' \"$@\"\n")
    wrapper.chmod(wrapper.stat().st_mode | stat.S_IXUSR)
    return str(wrapper), log


def _gui_starts(log) -> int:
    return len(log.read_text().splitlines()) if log.exists() else 0


def _run_gui(display: str, tmp_path, timeout=300):
    """Run one seed with --gui on ``display``; (process, how many times sumo-gui was started)."""
    wrapper, log = _counting_gui(tmp_path)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "DISPLAY": display, "GUISIM_BINARY": wrapper}
    p = subprocess.run([sys.executable, "-m", "react_cosim.cli", "run", NAME, "--gui", "--seeds", "0:1", "--in-process",
                        "--quiet", "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=timeout, env=env)
    return p, _gui_starts(log)


def test_display_forms():
    assert "DISPLAY is not set" in display_problem("")
    assert "not of the form" in display_problem("nonsense")
    n = _free_display()
    assert "nothing listens" in display_problem(f":{n}")
    assert "tcp 127.0.0.1:" in display_problem(f"127.0.0.1:{n}")


def test_gui_on_a_display_nothing_serves_is_one_line_at_once(tmp_path):
    p, gui_starts = _run_gui(f":{_free_display()}", tmp_path)
    assert p.returncode == 2
    assert p.stderr.strip().count("\n") == 0 and "no X server answers" in p.stderr and "Traceback" not in p.stderr
    assert gui_starts == 0  # refused by the display check, before sumo-gui (and TraCI's retries) began
    assert not (tmp_path / "out").exists()  # refused before anything was written


@pytest.mark.sumo
def test_gui_on_a_socket_that_is_no_x_server_gives_up_after_bounded_retries(tmp_path):
    n = _free_display()
    os.makedirs("/tmp/.X11-unix", exist_ok=True)
    path = f"/tmp/.X11-unix/X{n}"
    srv = socket.socket(socket.AF_UNIX)
    srv.bind(path)
    srv.listen(8)
    srv.settimeout(0.2)
    stop = threading.Event()

    def serve():  # accept and hang up: the display "exists" but speaks no X
        while not stop.is_set():
            try:
                srv.accept()[0].close()
            except OSError:
                pass

    th = threading.Thread(target=serve, daemon=True)
    th.start()
    try:
        assert display_problem(f":{n}") is None
        p, gui_starts = _run_gui(f":{n}", tmp_path)
    finally:
        stop.set()
        th.join(2)
        srv.close()
        os.unlink(path)
    errors = [line for line in p.stderr.splitlines() if line.startswith("error:")]
    assert p.returncode == 2 and len(errors) == 1 and "sumo-gui did not start" in errors[0]
    assert "Traceback" not in p.stderr
    # TraCI starts sumo-gui again after each early exit, at most retries + 1 times (its default: 61)
    assert 1 <= gui_starts <= GUI_CONNECT_RETRIES + 1 and GUI_CONNECT_RETRIES <= 10  # not TraCI's 60
