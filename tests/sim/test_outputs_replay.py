"""Per-episode outputs and replay: SUMO's own files, the trace, the kept replay files; episodes.csv
unchanged by them; ``react-cosim replay`` reproduces the recorded collision to the step, and a
tampered command log does not."""
import csv
import gzip
import os
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest
from conftest import ROOT

from react_cosim import scenario
from react_cosim.orchestrate import replay
from react_cosim.orchestrate.options import RunOptions
from react_cosim.orchestrate.run import run
from react_cosim.sim.outputs import TRACE_FIELDS, OutputOptions, ReplayError, parse_sumo_outputs, read_commands

HIGHWAY = ROOT / "scenarios" / "highway_truck_hides_rear_end_on_curve.yaml"
ALL = OutputOptions(sumo=("fcd", "fcd-csv", "ssm", "tripinfo", "collisions"), keep_replay=True, trace=True)


def _cli(*args, timeout=300):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "react_cosim.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, env=env)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Seed 0 of the highway scene (nominal: the ego crashes) with every output, and without any."""
    sc = scenario.load(HIGHWAY)
    base = tmp_path_factory.mktemp("plain")
    full = tmp_path_factory.mktemp("outputs")
    run(RunOptions(sc, range(0, 1), base, planner="nominal", quiet=True, mode="overwrite"))
    run(RunOptions(sc, range(0, 1), full, planner="nominal", quiet=True, mode="overwrite", outputs=ALL))
    return base, full


@pytest.mark.sumo
def test_outputs_leave_episodes_csv_byte_identical(runs):
    base, full = runs
    assert (base / "episodes.csv").read_bytes() == (full / "episodes.csv").read_bytes()
    assert not (base / "episodes").exists()  # off by default


@pytest.mark.sumo
def test_sumo_files_open_in_standard_readers(runs):
    ep = runs[1] / "episodes" / "0"
    root = ET.parse(ep / "fcd.xml").getroot()  # SUMO's own floating car data, as SUMO users expect it
    assert root.tag == "fcd-export"
    xml_rows = [(t.get("time"), v.get("id"), v.get("x"), v.get("speed")) for t in root.iter("timestep") for v in t]
    assert any(vid == "ego0" for _, vid, _, _ in xml_rows)
    with open(ep / "fcd.csv", newline="") as f:  # fcd-csv: the same rows beside it, comma-separated
        fcd = list(csv.DictReader(f))
    assert {"timestep_time", "vehicle_id", "vehicle_x", "vehicle_speed"} <= set(fcd[0])
    assert [(r["timestep_time"], r["vehicle_id"], r["vehicle_x"], r["vehicle_speed"]) for r in fcd] == xml_rows
    with open(ep / "collisions.csv", newline="") as f:
        cols = list(csv.DictReader(f, delimiter=";"))
    assert any("ego0" in (r["collision_collider"], r["collision_victim"]) for r in cols)
    with open(ep / "tripinfo.csv", newline="") as f:
        assert any(r["tripinfo_id"].startswith("bg_") for r in csv.DictReader(f, delimiter=";"))
    conflicts = ET.parse(ep / "ssm.xml").getroot().findall("conflict")
    assert conflicts and all(c.get("ego") == "ego0" for c in conflicts)
    assert {m.tag for m in conflicts[0]} >= {"minTTC", "PET"}


@pytest.mark.sumo
def test_trace_has_a_row_per_step_until_the_collision(runs):
    with gzip.open(runs[1] / "episodes" / "0" / "trace.csv.gz", "rt", newline="") as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == TRACE_FIELDS
    times = [float(r["t_s"]) for r in rows]
    assert times == sorted(times) and all(abs(b - a - 0.1) < 1e-6 for a, b in zip(times, times[1:]))
    with open(runs[1] / "episodes.csv", newline="") as f:
        collided_at = float(next(csv.DictReader(f))["collision_time_s"])
    assert times[-1] == pytest.approx(collided_at - 0.1)
    assert any(r["hazard_id"] for r in rows) and any(int(r["alerts_received"]) > 0 for r in rows)
    assert any(r["leader_gap_m"] for r in rows)
    assert all(r["react_active"] == "0" for r in rows)  # the nominal planner never fuses


@pytest.mark.sumo
def test_replay_reproduces_the_collision_to_the_step(runs):
    r = replay.replay(runs[1], 0)
    assert r.recorded["ego0"][0] == "1"  # the nominal ego crashed
    assert r.replayed == r.recorded and r.matches()


@pytest.mark.sumo
def test_replay_of_tampered_commands_differs(runs, tmp_path):
    import shutil

    copy = tmp_path / "run"
    shutil.copytree(runs[1], copy)
    path = copy / "episodes" / "0" / "commands.csv"
    lines = path.read_text().splitlines()
    cut = [ln if i == 0 or ",set_speed," not in ln else ln.rsplit(",", 2)[0] + ",0.0," for i, ln in enumerate(lines)]
    path.write_text("\n".join(cut) + "\n")  # the ego is told to stand still throughout
    p = _cli("replay", copy, "--seed", 0)
    assert p.returncode == 1 and "DIFFERENT" in p.stdout, p.stdout + p.stderr


@pytest.mark.sumo
def test_replay_cli_bad_inputs(runs, tmp_path):
    p = _cli("replay", runs[0], "--seed", 0)  # made without --keep-replay
    assert p.returncode == 2 and "episode.rou.xml: missing (was the run made with --keep-replay?)" in p.stderr
    assert "Traceback" not in p.stderr
    p = _cli("replay", tmp_path, "--seed", 0)
    assert p.returncode == 2 and "run.json" in p.stderr and "Traceback" not in p.stderr
    p = _cli("replay", runs[1], "--seed", 7)
    assert p.returncode == 2 and "no episode of seed 7" in p.stderr
    p = _cli("run", "--sumo-output", "fcd,radar", "--quiet")
    assert p.returncode == 2 and "--sumo-output 'fcd,radar'" in p.stderr


def test_parse_and_read_errors(tmp_path):
    assert parse_sumo_outputs("tripinfo, fcd") == ("fcd", "tripinfo")
    assert parse_sumo_outputs("fcd-csv") == ("fcd", "fcd-csv")  # the CSV comes from SUMO's fcd.xml
    with pytest.raises(ValueError, match="expected a comma-separated list"):
        parse_sumo_outputs("")
    bad = tmp_path / "commands.csv"
    bad.write_text("step,ego_id,command,arg0,arg1\n3,ego0,set_speed,fast,\n")
    with pytest.raises(ReplayError, match="line 2"):
        read_commands(bad)
    bad.write_text("step,ego_id,command,arg0,arg1\n3,ego0,teleport,1,\n")
    with pytest.raises(ReplayError, match="teleport"):
        read_commands(bad)
    with pytest.raises(ReplayError, match="--keep-replay"):
        read_commands(tmp_path / "absent.csv")


@pytest.mark.sumo
def test_replay_sumocfg_opens_the_episode_traffic_in_sumo(runs, tmp_path):
    """``sumo -c replay.sumocfg`` (as sumo-gui would open it) loads the episode's vehicles, the egos included."""
    import sumolib

    cfg = runs[1] / "episodes" / "0" / "replay.sumocfg"
    out = tmp_path / "tripinfo.xml"
    p = subprocess.run([sumolib.checkBinary("sumo"), "-c", str(cfg), "--end", "40", "--tripinfo-output", str(out),
                        "--tripinfo-output.write-unfinished", "true", "--no-step-log", "true"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr[-2000:]
    ids = {t.get("id") for t in ET.parse(out).getroot().iter("tripinfo")}
    assert "ego0" in ids and len(ids) > 10


def test_command_log_values_are_checked(tmp_path):
    bad = tmp_path / "commands.csv"
    head = "step,ego_id,command,arg0,arg1\n"
    for line, words in [("3,ego0,set_speed,nan,", "finite"), ("3,ego0,set_speed,-1.0,", "finite"),
                        ("3,ego9,set_speed,1.0,", "not an ego"), ("3,ego0,change_lane,-1,2.0", "lane index"),
                        ("-2,ego0,set_speed,1.0,", "step -2"), ("3,ego0,change_lane,1,inf", "duration")]:
        bad.write_text(head + line + "\n")
        with pytest.raises(ReplayError, match=words):
            read_commands(bad, {"ego0"})
    bad.write_bytes(head.encode() + b"3,ego0,set_speed,\xff\xfe,\n")
    with pytest.raises(ReplayError, match="not a readable"):
        read_commands(bad, {"ego0"})


@pytest.mark.sumo
def test_overwrite_removes_the_episode_folders_of_the_run_it_replaces(tmp_path):
    sc = scenario.load(HIGHWAY)
    out = tmp_path / "run"
    run(RunOptions(sc, range(0, 1), out, planner="nominal", quiet=True, incidents=False,
               outputs=OutputOptions(trace=True)))
    assert (out / "episodes" / "0" / "trace.csv.gz").exists()
    run(RunOptions(sc, range(0, 1), out, planner="nominal", quiet=True, incidents=False, mode="overwrite"))
    assert not (out / "episodes").exists()


def test_a_new_run_refuses_an_episodes_folder_it_did_not_write(tmp_path):
    from react_cosim.report import outdir

    (tmp_path / "episodes" / "0").mkdir(parents=True)
    (tmp_path / "episodes" / "0" / "mine.txt").write_text("a user's file")
    with pytest.raises(outdir.OutputError, match="episodes: exists"):
        outdir.prepare(tmp_path, "new", {"config_hash": "x"})
    assert (tmp_path / "episodes" / "0" / "mine.txt").exists()


@pytest.mark.sumo
def test_replay_refuses_a_failed_episode(runs, tmp_path):
    import shutil

    copy = tmp_path / "run"
    shutil.copytree(runs[1], copy)
    text = (copy / "episodes.csv").read_text().replace(",ok,", ",failed,", 1)
    (copy / "episodes.csv").write_text(text)
    with pytest.raises(ReplayError, match="did not finish"):
        replay.replay(copy, 0)


def test_fcd_xml_to_csv_keeps_every_road_user_and_step(tmp_path):
    from react_cosim.sim.outputs import fcd_xml_to_csv

    xml = tmp_path / "fcd.xml"
    xml.write_text('<fcd-export><timestep time="0.00"><vehicle id="a" x="1.5" speed="2"/></timestep>'
                   '<timestep time="0.10"><vehicle id="a" x="1.7" speed="2" lane="e_0"/><person id="p" x="9"/>'
                   '</timestep><timestep time="0.20"/></fcd-export>')
    assert fcd_xml_to_csv(xml, tmp_path / "fcd.csv") == 3
    with open(tmp_path / "fcd.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["timestep_time", "vehicle_id", "vehicle_x", "vehicle_speed", "vehicle_lane", "person_id", "person_x"]
    assert rows[1:] == [["0.00", "a", "1.5", "2", "", "", ""], ["0.10", "a", "1.7", "2", "e_0", "", ""],
                        ["0.10", "", "", "", "", "p", "9"]]


INTERSECTION = ROOT / "scenarios" / "intersection_crash_just_past_t_junction_exit.yaml"


def _cli_in(cwd, *args, timeout=300):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "react_cosim.cli", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, env=env)


@pytest.fixture(scope="module")
def own_run(tmp_path_factory):
    """A run of a scenario file given by a relative path (the user's own ``my.yaml``), with --keep-replay."""
    a = tmp_path_factory.mktemp("a")
    text = INTERSECTION.read_text().replace("../sumo_networks/", f"{ROOT}/sumo_networks/")
    (a / "my.yaml").write_text(text)
    p = _cli_in(a, "run", "my.yaml", "--seeds", "0", "--keep-replay", "--in-process", "--quiet", "--out", "run")
    assert p.returncode == 0, p.stderr
    return a / "run"


@pytest.mark.sumo
def test_replay_of_a_run_made_in_another_folder_uses_its_recorded_scenario(own_run, tmp_path):
    (own_run.parent / "my.yaml").write_text((own_run.parent / "my.yaml").read_text().replace("duration_s: 70", "duration_s: 12"))
    p = _cli_in(tmp_path, "replay", own_run, "--seed", 0)  # my.yaml is not found from here, and was edited
    assert p.returncode == 0, p.stdout + p.stderr
    assert "ego0: recorded collision at" in p.stdout and p.stdout.strip().endswith("same")


def _copy(run_dir, tmp_path):
    import shutil

    copy = tmp_path / "run"
    shutil.copytree(run_dir, copy)
    return copy, copy / "episodes" / "0"


@pytest.mark.sumo
def test_replay_refuses_a_run_record_that_was_edited(own_run, tmp_path):
    import json

    copy, _ = _copy(own_run, tmp_path)
    ident = json.loads((copy / "run.json").read_text())
    ident["resolved"]["scenario"]["duration_s"] = 12.0
    (copy / "run.json").write_text(json.dumps(ident))
    p = _cli_in(tmp_path, "replay", copy, "--seed", 0)
    assert p.returncode == 2 and "does not hash to its config_hash" in p.stderr and "Traceback" not in p.stderr
    del ident["resolved"]["scenario"]["egos"][0]["route"]
    (copy / "run.json").write_text(json.dumps(ident))
    p = _cli_in(tmp_path, "replay", copy, "--seed", 0)
    assert p.returncode == 2 and "resolved.scenario.egos[0]: expected the fields" in p.stderr


@pytest.mark.sumo
def test_replay_of_a_header_only_command_log_is_refused(own_run, tmp_path):
    copy, ep = _copy(own_run, tmp_path)
    (ep / "commands.csv").write_text("step,ego_id,command,arg0,arg1\n")
    p = _cli_in(tmp_path, "replay", copy, "--seed", 0)
    assert p.returncode == 2 and "holds no command for ego0" in p.stderr and "same" not in p.stdout


@pytest.mark.sumo
def test_replay_of_a_command_log_with_a_step_cut_out_is_refused(own_run, tmp_path):
    copy, ep = _copy(own_run, tmp_path)
    lines = (ep / "commands.csv").read_text().splitlines()
    del lines[len(lines) // 2]
    (ep / "commands.csv").write_text("\n".join(lines) + "\n")
    p = _cli_in(tmp_path, "replay", copy, "--seed", 0)
    assert p.returncode == 2 and "speed command for ego0" in p.stderr and "Traceback" not in p.stderr


@pytest.mark.sumo
def test_replay_of_a_command_log_cut_short_differs(own_run, tmp_path):
    copy, ep = _copy(own_run, tmp_path)
    lines = (ep / "commands.csv").read_text().splitlines()
    (ep / "commands.csv").write_text("\n".join(lines[:-3]) + "\n")  # the last steps before the crash gone
    p = _cli_in(tmp_path, "replay", copy, "--seed", 0)
    assert p.returncode == 1 and "DIFFERENT (it left the recorded commands at step" in p.stdout, p.stdout + p.stderr


@pytest.mark.sumo
def test_replay_of_a_route_file_with_an_extra_vehicle_is_refused(own_run, tmp_path):
    copy, ep = _copy(own_run, tmp_path)
    text = (ep / "episode.rou.xml").read_text()
    extra = '    <vehicle id="intruder" type="passenger" depart="1.00" departLane="0"><route edges="c2t t2e"/></vehicle>\n'
    (ep / "episode.rou.xml").write_text(text.replace("</routes>", extra + "</routes>"))
    p = _cli_in(tmp_path, "replay", copy, "--seed", 0)
    assert p.returncode == 2 and "episode.rou.xml, line" in p.stderr and "differs from the route file" in p.stderr


@pytest.mark.sumo
@pytest.mark.parametrize("kind", ["fifo", "dev_zero", "folder"])
def test_replay_refuses_kept_files_that_are_not_regular_files(own_run, tmp_path, kind):
    copy, ep = _copy(own_run, tmp_path)
    target = ep / "commands.csv"
    target.unlink()
    if kind == "fifo":
        os.mkfifo(target)
    elif kind == "dev_zero":
        target.symlink_to("/dev/zero")
    else:
        target.mkdir()
    p = _cli_in(tmp_path, "replay", copy, "--seed", 0, timeout=120)  # used to hang on the first two
    assert p.returncode == 2 and "commands.csv: not a regular file" in p.stderr and "Traceback" not in p.stderr
    (copy / "run.json").unlink()
    os.mkfifo(copy / "run.json")
    p = _cli_in(tmp_path, "replay", copy, "--seed", 0, timeout=120)
    assert p.returncode == 2 and "run.json: not a regular file" in p.stderr


@pytest.mark.sumo
def test_replay_of_a_speed_no_vehicle_drives_is_refused_on_its_line(own_run, tmp_path):
    copy, ep = _copy(own_run, tmp_path)
    lines = (ep / "commands.csv").read_text().splitlines()
    k = next(i for i, ln in enumerate(lines) if ",set_speed," in ln)
    lines[k] = lines[k].rsplit(",", 2)[0] + ",1e300,"
    (ep / "commands.csv").write_text("\n".join(lines) + "\n")
    p = _cli_in(tmp_path, "replay", copy, "--seed", 0)
    assert p.returncode == 2 and "Traceback" not in p.stderr and "is not known" not in p.stderr
    assert f"commands.csv, line {k + 1}: speed '1e300': expected a finite number from 0 to 100 m/s" in p.stderr


@pytest.mark.sumo
def test_replay_of_a_scenario_that_draws_its_incident_and_reroutes_the_ego(tmp_path):
    """The kept route file is the one staged after the per-seed draw (egos and actors rerouted):
    an untouched run replays to the same collisions (it was refused as 'differs' before)."""
    out = tmp_path / "drawn"
    p = _cli("run", ROOT / "scenarios" / "downtown_van_hides_crash_on_a_drawn_street.yaml", "--seeds", "0",
             "--planner", "nominal", "--keep-replay", "--in-process", "--quiet", "--out", out)
    assert p.returncode == 0, p.stderr[-2000:]
    p = _cli("replay", out, "--seed", "0")
    assert p.returncode == 0, p.stdout[-1000:] + p.stderr[-1000:]
    assert "same" in p.stdout.lower()
