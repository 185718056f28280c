"""Inputs that used to validate and then crash or silently change a run (issue: trustworthy runs).

Each case writes a copy of a packaged scenario with one change and checks that ``validate`` (and
``run``) exit 2 naming the file and the field, without a traceback."""
import os
import resource
import subprocess
import sys

import pytest
import yaml
from conftest import ROOT

from react_cosim import scenario

BASE = ROOT / "scenarios" / "highway_truck_hides_rear_end_on_curve.yaml"


def _copy(tmp_path, text: str, name="case.yaml"):
    p = tmp_path / name
    p.write_text(text.replace("../sumo_networks/", str(ROOT / "sumo_networks") + "/"))
    return p


def _mutated(tmp_path, fn):
    data = yaml.safe_load(BASE.read_text())
    fn(data)
    return _copy(tmp_path, yaml.safe_dump(data, sort_keys=False))


def _cli(*args, timeout=120, preexec=None):
    return subprocess.run([sys.executable, "-m", "react_cosim.cli", *map(str, args)], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout, preexec_fn=preexec)


def _refused(p, words):
    assert p.returncode == 2, (p.returncode, p.stdout[-500:], p.stderr[-1500:])
    assert "Traceback" not in p.stderr
    assert words in p.stderr, p.stderr[-1500:]


@pytest.mark.parametrize("mutate, words", [
    (lambda d: d.update(duration_s=float("nan")), "duration_s: expected a finite number, got nan"),
    (lambda d: d["incidents"][0].update(pos_m=float("nan")), "incidents[0].pos_m: expected a finite number"),
    (lambda d: d["rsus"][0].update(sensing_radius_m=float("nan")), "rsus[0].sensing_radius_m: expected a finite number"),
    (lambda d: d["egos"][0].update(depart_s=float("inf")), "egos[0].depart_s: expected a finite number, got inf"),
    (lambda d: d["egos"][0].update(depart_s=1e40), "egos[0].depart_s: expected a value <= 86400.0"),
    (lambda d: d["actors"][0].update(depart_speed_mps=float("-inf")), "actors[0].depart_speed_mps: expected a finite"),
    (lambda d: d["actors"][0].update(speed_factor=0.1), "actors[0].speed_factor: expected a value >= 0.3"),
    (lambda d: d["actors"][0].update(speed_factor="slow"), "actors[0].speed_factor: expected a number"),
    (lambda d: d.update(version=1.0), "version: expected 1"),
    (lambda d: d.update(duration_s=0.05), "duration_s: expected at least one step"),
    (lambda d: d.update(name="../../../somewhere/escape"), "name: expected a name usable as a folder name"),
    (lambda d: d["incidents"].append(dict(d["incidents"][0])), "incidents: ids must be unique, duplicated: crash"),
    (lambda d: d["rsus"][0].update(position=[float("nan"), 0.0]) or d["rsus"][0].pop("at"), "rsus[0].position: expected"),
])
def test_values_that_validate_no_more(tmp_path, mutate, words):
    path = _mutated(tmp_path, mutate)
    _refused(_cli("validate", path), words)
    assert str(path) in _cli("validate", path).stderr


def test_nan_through_set_is_refused():
    _refused(_cli("run", BASE, "--set", "egos.0.depart_s=.nan", "--quiet"), "egos[0].depart_s: expected a finite number")


def test_duplicate_keys_are_refused(tmp_path):
    text = BASE.read_text().replace("duration_s: 110", "duration_s: 110\nduration_s: 5")
    assert "duration_s: 5" in text
    _refused(_cli("validate", _copy(tmp_path, text)), "key 'duration_s' is given twice in one mapping (line")


def test_unquoted_seed_range_is_a_range_not_base_60(tmp_path):
    lines = [ln for ln in BASE.read_text().splitlines() if not ln.startswith("seeds:")] + ["seeds: 10:20"]
    assert scenario.load(_copy(tmp_path, "\n".join(lines) + "\n")).seeds == range(10, 20)


def test_key_file_that_is_not_a_key_fails_validate(tmp_path):
    (tmp_path / "key.pem").write_text("just some text\n")
    path = _mutated(tmp_path, lambda d: d["rsus"][0].update(key_file=str(tmp_path / "key.pem")))
    _refused(_cli("validate", path), "rsus[0].key_file: cannot read an Ed25519 private key")


@pytest.mark.parametrize("text, words", [
    ("version: 1\nname: x\nnetwork: " + "[" * 20000, "nested deeper than 40 levels"),
    ("version: 1\nname: x\nduration_s: " + "9" * 5000, "integer with more than 30 digits"),
    ("version: 1\nname: [1, 2", "not valid YAML"),
])
def test_hostile_yaml_is_a_clean_error(tmp_path, text, words):
    _refused(_cli("validate", _copy(tmp_path, text)), words)


def test_alias_bomb_is_refused_quickly_within_a_memory_limit(tmp_path):
    levels = ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for k, name in enumerate("bcdefghi"):
        prev = "abcdefghi"[k]
        levels.append(f"{name}: &{name} [" + ",".join([f"*{prev}"] * 9) + "]")
    data = yaml.safe_load(BASE.read_text())
    text = yaml.safe_dump(data, sort_keys=False) + "\n".join(["bomb:"] + ["  " + ln for ln in levels]) + "\n"
    text += "attackers:\n  - {id: rogue, position: [0, 0], kinds: *i}\n"

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (1 << 31, 1 << 31))  # 2 GiB of address space at most

    _refused(_cli("validate", _copy(tmp_path, text), timeout=60, preexec=limit), "more than 16 aliases")


def test_unreadable_file_is_a_clean_error(tmp_path, monkeypatch):
    path = _copy(tmp_path, BASE.read_text())

    def denied(self):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(type(path), "read_bytes", denied)
    with pytest.raises(scenario.ScenarioError, match="cannot read the file: Permission denied"):
        scenario.load(path)


@pytest.mark.parametrize("seeds", ["0:99999999999999999999999", "2147483648:2147483649", "3:1", "x"])
def test_bad_seed_ranges_are_clean_errors(seeds):
    _refused(_cli("run", BASE, "--seeds", seeds, "--quiet"), "--seeds: seed range")


def test_long_override_is_refused():
    _refused(_cli("run", BASE, "--set", "name=" + "x" * 3000, "--quiet"), "longer than 2000 characters")


def test_every_packaged_scenario_still_validates():
    p = _cli("validate", *sorted((ROOT / "scenarios").glob("*.yaml")))
    assert p.returncode == 0, p.stderr
    assert os.linesep.join(p.stdout.splitlines()).count("ok ") == 20  # 12, and issue 28's eight benchmark scenes


def test_a_key_file_of_another_algorithm_and_odd_digits_in_set_are_clean_errors(tmp_path):
    from cryptography.hazmat.primitives import serialization
    from cryptography.hazmat.primitives.asymmetric import ec

    pem = ec.generate_private_key(ec.SECP256R1()).private_bytes(serialization.Encoding.PEM,
                                                              serialization.PrivateFormat.PKCS8,
                                                              serialization.NoEncryption())
    (tmp_path / "ec.pem").write_bytes(pem)
    path = _mutated(tmp_path, lambda d: d["rsus"][0].update(key_file=str(tmp_path / "ec.pem")))
    _refused(_cli("validate", path), "not an Ed25519 one")
    _refused(_cli("run", BASE, "--set", "egos.²=3", "--quiet"), "is not an index of")


@pytest.mark.parametrize("key", ["network", "buildings"])
def test_a_path_with_a_nul_character_is_refused(tmp_path, key):
    """Found by the loader's property test: a NUL in a path made pathlib raise ValueError."""
    p = _mutated(tmp_path, lambda d: d.update({key: "x\x00y.net.xml" if key == "network" else "x\x00.poly.xml"}))
    _refused(_cli("validate", p), f"{key}: expected a path to a")


def test_an_actors_speed_factor_reaches_sumo_and_is_left_out_by_default(tmp_path):
    """``actors: speed_factor`` (new-scenario's slower van) becomes SUMO's speedFactor of that
    vehicle; without it the route file is as before (no attribute)."""
    from react_cosim.scenario.conditions import get
    from react_cosim.sim.setup import routes_xml

    plain = scenario.load(BASE)
    slow = scenario.load(_mutated(tmp_path, lambda d: d["actors"][0].update(speed_factor=0.85)))
    actor = plain.actors[0].actor_id
    assert slow.actors[0].speed_factor == 0.85 and plain.actors[0].speed_factor is None
    line = next(ln for ln in routes_xml(slow, 0, get(slow.conditions)).splitlines() if f'id="{actor}"' in ln)
    assert 'speedFactor="0.85"' in line
    assert "speedFactor" not in next(ln for ln in routes_xml(plain, 0, get(plain.conditions)).splitlines()
                                     if f'id="{actor}"' in ln and "<vehicle" in ln)
