"""Small CLI reproductions of issue 26: a mistyped scenario name suggests the packaged ones, the
video format is its own option (``--video SCENARIO`` reads the scenario), one seed ``--seeds N``
is documented, and each progress line names its planner."""
import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT

from react_cosim.cli import build_parser
from react_cosim.cli.watch import outputs_from_args

NAME = "intersection_crash_just_past_t_junction_exit"


def _cli(cwd, *args, timeout=300):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "react_cosim.cli", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, env=env)


def test_a_mistyped_scenario_name_suggests_the_nearest_packaged_ones(tmp_path):
    p = _cli(tmp_path, "run", "downtown_midblock_crash_hiden_by_van", "--quiet")
    assert p.returncode == 2 and "Traceback" not in p.stderr and p.stderr.strip().count("\n") == 0
    assert "downtown_midblock_crash_hiden_by_van: file not found; did you mean downtown_midblock_crash_hidden_by_van" \
        in p.stderr
    assert "'react-cosim list'" in p.stderr
    p = _cli(tmp_path, "validate", "qqqq_zzzz")  # nothing close: still points at the list
    assert p.returncode == 2 and "qqqq_zzzz: file not found; no packaged scenario of that name" in p.stderr
    p = _cli(tmp_path, "validate", tmp_path / "absent.yaml")  # a path is reported as it is
    assert p.returncode == 2 and p.stderr.strip().endswith("absent.yaml: file not found")


def _outputs(*argv):
    return outputs_from_args(build_parser().parse_args(["run", *argv]))


def test_video_before_the_scenario_reads_the_scenario():
    args = build_parser().parse_args(["run", "--video", "downtown_midblock_crash_hidden_by_van", "--seeds", "0:1"])
    assert args.scenario == "downtown_midblock_crash_hidden_by_van" and args.video is True
    assert _outputs("--video")[0].video == "mp4"
    assert _outputs("--video", "--video-format", "gif")[0].video == "gif"
    assert _outputs()[0].video is None
    opts, problem = _outputs("--video-format", "gif")
    assert opts is None and "--video-format gif: only with --video" in problem


def test_one_seed_is_documented_and_runs_that_seed():
    from react_cosim.world.seeds import parse_seed_range

    run = next(a for a in build_parser()._subparsers._group_actions[0].choices["run"]._actions if "--seeds" in a.option_strings)
    assert "one seed N" in run.help
    assert parse_seed_range("3") == range(3, 4)
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "`--seeds 3` is seed 3 alone" in readme


@pytest.mark.sumo
def test_progress_lines_name_the_planner_of_each_block(tmp_path):
    p = _cli(tmp_path, "run", NAME, "--seeds", "0", "--planner", "rule", "--baseline", "nominal", "--in-process",
             "--out", tmp_path / "o")
    assert p.returncode == 0, p.stderr
    lines = [ln.strip("\r") for ln in p.stderr.splitlines() if "seed 0:" in ln]
    assert [ln.split(":")[0] for ln in lines] == ["[1/1] planner nominal, seed 0", "[1/1] planner rule, seed 0"]


def test_rsu_keys_are_random_per_run_and_the_docs_say_so():
    from react_cosim import scenario
    from react_cosim.sim import setup
    from react_cosim.wire import signing

    sc = scenario.load(ROOT / "scenarios" / f"{NAME}.yaml")
    rsu = sc.rsus[0]
    assert rsu.key_file is None and setup.rsu_key_seed(rsu) != setup.rsu_key_seed(rsu)  # fresh per run
    doc = (ROOT / "docs" / "scenario.md").read_text(encoding="utf-8")
    key_line = next(ln for ln in doc.splitlines() if ln.strip().startswith("key_file:"))
    assert "random key per run" in key_line and "derived" not in key_line
    assert "scenario name" not in signing.__doc__ and "random bytes drawn for each run" in " ".join(signing.__doc__.split())


def test_readme_says_what_an_install_takes_and_that_index_warnings_are_harmless():
    readme = " ".join((ROOT / "README.md").read_text(encoding="utf-8").split())
    install = readme.index("pip install -e '.[test]'")
    note = readme[install:install + 3000]
    assert "about a minute on a 2-core machine" in note and "1 min 2 s" in note
    assert "is ignored: it is neither a file nor a directory" in note and "harmless" in note


def test_no_test_asserts_an_elapsed_wall_time():
    """At load 10 a bound on elapsed time is noise: tests assert behaviour (issue 26)."""
    import re

    timed = re.compile(r"assert[^\n]*(took_s|elapsed|time\.monotonic\(\)|time\.time\(\)|perf_counter\(\))")
    here = Path(__file__).resolve()
    offenders = [f"{p.relative_to(ROOT)}:{n}" for p in sorted((ROOT / "tests").rglob("*.py")) if p.resolve() != here
                 for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1) if timed.search(line)]
    assert offenders == []
