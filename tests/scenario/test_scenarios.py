"""Strict scenario validation: packaged files pass, broken copies fail with exit 2 and a clear message."""

import pytest
import yaml
from conftest import ROOT, SCENARIOS, run_cli

from react_cosim import scenario


def test_at_least_nine_scenarios_three_per_family():
    fams = {}
    for p in SCENARIOS:
        fams.setdefault(scenario.load(p).family, []).append(p)
    assert len(SCENARIOS) >= 9
    assert all(len(fams.get(f, [])) >= 3 for f in ("intersection", "highway", "downtown")), fams


def test_validate_cli_accepts_all_packaged():
    out = run_cli("validate", *SCENARIOS)
    assert out.returncode == 0, out.stderr
    assert out.stdout.count("ok  ") == len(SCENARIOS)


def _broken(tmp_path, mutate):
    src = ROOT / "scenarios" / "highway_truck_hides_rear_end_on_curve.yaml"
    data = yaml.safe_load(src.read_text())
    data["network"] = str((ROOT / "sumo_networks/highway/highway.net.xml").resolve())
    mutate(data)
    dst = tmp_path / "broken.yaml"
    dst.write_text(yaml.safe_dump(data))
    return dst


@pytest.mark.parametrize("mutate, field, words", [
    (lambda d: d.update(colour="red"), "colour", "unknown key"),
    (lambda d: d.update(duration_s="long"), "duration_s", "expected a number"),
    (lambda d: d.update(network="nowhere/missing.net.xml"), "network", "file not found"),
    (lambda d: d.update(duration_s=-5), "duration_s", "expected a value > 0"),
    (lambda d: d["egos"][0].update(depart_lane=7), "egos[0].depart_lane", "lane index below"),
    (lambda d: d["egos"][0].update(route=["hw_e_a", "hw_e_c"]), "egos[0].route[1]", "not reachable"),
    (lambda d: d["incidents"][0].update(type="meteor"), "incidents[0].type", "expected one of"),
    (lambda d: d["incidents"][0]["trigger"].update(ego="ghost"), "incidents[0].trigger.ego", "expected the id"),
    (lambda d: d.update(version=2), "version", "expected 1"),
])
def test_broken_copy_fails_cleanly(tmp_path, mutate, field, words):
    path = _broken(tmp_path, mutate)
    out = run_cli("validate", path)
    assert out.returncode == 2
    assert "Traceback" not in out.stderr
    assert str(path) in out.stderr and f"{field}:" in out.stderr and words in out.stderr, out.stderr


def test_run_with_broken_scenario_exits_2_without_traceback(tmp_path):
    path = _broken(tmp_path, lambda d: d.update(duration_s=-1))
    out = run_cli("run", path, "--seeds", "0:1", "--out", tmp_path / "o")
    assert out.returncode == 2 and "Traceback" not in out.stderr and "duration_s" in out.stderr


def test_bad_seed_range_is_a_clear_error(tmp_path):
    out = run_cli("run", SCENARIOS[0], "--seeds", "5:2", "--out", tmp_path)
    assert out.returncode == 2 and "--seeds" in out.stderr and "Traceback" not in out.stderr


def test_not_yaml_and_not_mapping(tmp_path):
    p = tmp_path / "x.yaml"
    p.write_text("version: [1\n")
    with pytest.raises(scenario.ScenarioError, match="not valid YAML"):
        scenario.load(p)
    p.write_text("- 1\n- 2\n")
    with pytest.raises(scenario.ScenarioError, match="expected a mapping"):
        scenario.load(p)


def test_missing_file_named():
    with pytest.raises(scenario.ScenarioError, match="file not found"):
        scenario.load("does/not/exist.yaml")


def test_set_overrides_apply_and_bad_ones_fail_cleanly(tmp_path):
    sc = scenario.load(SCENARIOS[0], ["rsus.0.comm_range_m=50", "channel.loss_p=0.25"])
    assert sc.rsus[0].comm_range_m == 50.0 and sc.channel.loss_p == 0.25
    for bad in ("rsus.7.comm_range_m=1", "channel.loss_p=2", "nonsense", "duration_s.x=1"):
        out = run_cli("run", SCENARIOS[0], "--seeds", "0:1", "--set", bad, "--out", tmp_path)
        assert out.returncode == 2 and "Traceback" not in out.stderr, (bad, out.stderr)


def test_rsu_placement_and_attackers_validated(tmp_path):
    path = _broken(tmp_path, lambda d: d.update(rsus=[{"id": "r", "at": {"edge": "nope", "pos_m": 1}}],
                                                attackers=[{"id": "x", "position": [0, 0], "kinds": ["teleport"]}]))
    out = run_cli("validate", path)
    assert out.returncode == 2
    assert "rsus[0].at.edge" in out.stderr and "attackers[0].kinds" in out.stderr
