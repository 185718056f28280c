"""The CLI from a user's folder: packaged scenarios by name, results under ./results, --baseline rules."""
import csv
import os
import subprocess
import sys

import pytest
from conftest import ROOT, SCENARIOS

NAME = "intersection_crash_just_past_t_junction_exit"


def _cli(cwd, *args, timeout=300):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "react_cosim.cli", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, env=env)


def test_list_names_the_packaged_scenarios_from_any_folder(tmp_path):
    p = _cli(tmp_path, "list")
    assert p.returncode == 0, p.stderr
    names = [line for line in p.stdout.splitlines() if line and not line.startswith((" ", "("))]
    assert len(names) == len(SCENARIOS) == 20 and NAME in names  # 12, and issue 28's eight benchmark scenes


@pytest.mark.sumo
def test_run_by_name_writes_under_the_current_folder(tmp_path):
    p = _cli(tmp_path, "run", NAME, "--seeds", "0:1", "--planner", "rule", "--in-process", "--quiet")
    assert p.returncode == 0, p.stderr
    rows = list(csv.DictReader(open(tmp_path / "results" / NAME / "latest" / "episodes.csv", encoding="utf-8")))
    assert [(r["seed"], r["planner"], r["status"]) for r in rows] == [("0", "rule", "ok")]


def test_unknown_name_is_a_clear_error(tmp_path):
    p = _cli(tmp_path, "run", "no_such_scenario", "--quiet")
    assert p.returncode == 2 and "no_such_scenario: file not found" in p.stderr and "Traceback" not in p.stderr


def test_baseline_equal_to_the_scenarios_planner_is_refused(tmp_path):
    p = _cli(tmp_path, "run", NAME, "--baseline", "nominal", "--quiet")  # the scenario's planner is nominal
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert "--baseline nominal: the planner to compare is nominal as well (the scenario)" in p.stderr
    p = _cli(tmp_path, "run", NAME, "--planner", "rule", "--baseline", "rule", "--quiet")
    assert p.returncode == 2 and "(--planner)" in p.stderr


@pytest.mark.sumo
def test_baseline_without_planner_compares_the_scenarios_planner(tmp_path):
    """It used to switch silently to rule; now the scenario's planner (nominal) is compared."""
    p = _cli(tmp_path, "run", NAME, "--seeds", "0:1", "--baseline", "alert_brake", "--in-process", "--quiet",
             "--out", tmp_path / "o")
    assert p.returncode == 0, p.stderr
    assert {r["planner"] for r in csv.DictReader(open(tmp_path / "o" / "episodes.csv"))} == {"nominal"}
    assert {r["planner"] for r in csv.DictReader(open(tmp_path / "o" / "baseline_alert_brake" / "episodes.csv"))} \
        == {"alert_brake"}


def test_bad_vlm_option_names_the_field(tmp_path):
    p = _cli(tmp_path, "run", NAME, "--planner", "vlm", "--vlm-max-new-tokens", "2", "--quiet")
    assert p.returncode == 2 and "planner.vlm.max_new_tokens: expected a value >= 8" in p.stderr


def test_list_into_a_reader_that_stops_early_is_quiet(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "PYTHONUNBUFFERED": "1"}  # every line is written at once
    p = subprocess.run(f"{sys.executable} -m react_cosim.cli list | head -n 1", shell=True, cwd=tmp_path,
                       capture_output=True, text=True, timeout=120, env=env)
    assert p.stdout.strip() and "Traceback" not in p.stderr and "BrokenPipe" not in p.stderr


@pytest.mark.parametrize("endpoint, words", [
    ("tcp/0.0.0.0:47123", "reaches beyond this machine"), ("tcp/:7447", "names no host"),
    ("tcp/no-such-host.invalid:7447", "cannot be resolved"), ("udp/127.0.0.1:7447", "is not of the form"),
])
def test_endpoints_beyond_loopback_or_malformed_are_refused(tmp_path, endpoint, words):
    p = _cli(tmp_path, "run", NAME, "--seeds", "0:1", "--quiet", "--zenoh-endpoint", endpoint)
    assert p.returncode == 2 and words in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "results").exists()


def test_a_participant_without_credentials_says_what_it_needs(tmp_path):
    p = _cli(tmp_path, "vehicle", "--connect", "tcp/127.0.0.1:7447", "--ego", "ego0")
    assert p.returncode == 2 and "--secret-file: required" in p.stderr


def test_beyond_loopback_only_tls_even_with_allow_remote(tmp_path):
    p = _cli(tmp_path, "run", NAME, "--seeds", "0:1", "--quiet", "--allow-remote", "--zenoh-endpoint", "tcp/0.0.0.0:47123")
    assert p.returncode == 2 and "beyond loopback only tls/ endpoints are allowed" in p.stderr
