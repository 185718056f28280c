"""Planner plug-ins (issue 28, item 4): found by entry point without loading, or named module:factory
on the command line and in study files (never in a scenario file); loaded and guarded in the ego
role; their name and version in the configuration hash; listed by --help."""
import csv
import math
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT

from react_cosim import scenario
from react_cosim.orchestrate import compose
from react_cosim.report.results import episode_rows
from react_cosim.scenario import fields, plugins
from react_cosim.scenario.settings import PLANNERS, PlannerSettings, planner_names
from react_cosim.study import spec
from react_cosim.vehicle import planners
from react_cosim.vehicle import plugins as loader
from react_cosim.vehicle.react import prompt
from react_cosim.vehicle.react.backends import QueryState

HERE = Path(__file__).resolve().parent
SCENARIO = ROOT / "scenarios" / "intersection_crash_just_past_t_junction_exit.yaml"
REF = "planner_plugin_helper:make_stop"
CTX = prompt.Context(hazards=((2, 40.0, 0.0, 0.0, 40.0),), waypoints=((10.0, 0.0),), history=(),
                     nominal=tuple((0.5 * j, 5.0 * j, 0.0) for j in range(1, 7)), speed_mps=10.0,
                     speed_limit_mps=14.0)
STATE = QueryState(speed_mps=10.0, hazard_ahead_m=40.0, brake_limit_mps2=6.0, t_h_s=0.0)


def _dist(folder: Path, name: str, version: str, entry_points: dict) -> Path:
    """A distribution's installed metadata (a ``.dist-info`` folder) declaring ``entry_points``."""
    d = folder / f"{name.replace('-', '_')}-0.dist-info"
    d.mkdir(parents=True, exist_ok=True)
    (d / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n")
    (d / "entry_points.txt").write_text(f"[{plugins.GROUP}]\n" + "".join(f"{k} = {v}\n" for k, v in entry_points.items()))
    return d


@pytest.fixture
def site(tmp_path, monkeypatch):
    """A folder on sys.path where tests install distributions' metadata (entry points re-read)."""
    folder = tmp_path / "site"
    folder.mkdir()
    monkeypatch.syspath_prepend(str(folder))
    plugins.refresh()
    yield folder
    plugins.refresh()


def test_a_registered_plugin_is_a_planner_name_and_builtins_cannot_be_shadowed(site):
    _dist(site, "react-fake-planner", "1.2.3", {"fake_stop": REF, "rule": REF, "bad:name": REF})
    _dist(site, "react-other-a", "1", {"twice": REF})
    _dist(site, "react-other-b", "2", {"twice": REF})
    plugins.refresh()
    found = plugins.discover(PLANNERS)
    assert found.names() == ("fake_stop",)
    assert found.get("fake_stop").describe() == "fake_stop (react-fake-planner 1.2.3)"
    problems = " | ".join(found.problems)
    assert "'rule' (react-fake-planner 1.2.3) refused: 'rule' is a built-in planner" in problems
    assert "'twice' refused: declared by 2 distributions (react-other-a 1, react-other-b 2)" in problems
    assert "'bad:name'" in problems and "expected a plain name" in problems
    assert planner_names() == (*PLANNERS, "fake_stop")
    assert fields.from_wire(PlannerSettings, {"name": "fake_stop"}, "planner").name == "fake_stop"
    with pytest.raises(fields.SettingsError, match="expected one of nominal, .*fake_stop or a plug-in's module:factory"):
        fields.from_wire(PlannerSettings, {"name": "twice"}, "planner")
    # the built-in name keeps its built-in planner
    assert type(planners.make_backend(PlannerSettings(name="rule"))).__name__ == "RulePlanner"
    with pytest.raises(loader.PluginError, match="declared by 2 distributions"):
        loader.reference("twice")


def test_discovery_reads_names_without_importing_the_plugin(site):
    _dist(site, "react-lazy", "1", {"lazy": "module_that_does_not_exist:make"})
    plugins.refresh()
    assert "lazy" in planner_names()
    assert "module_that_does_not_exist" not in sys.modules
    with pytest.raises(loader.PluginError, match=r"planner plug-in 'lazy' \(module_that_does_not_exist:make, from "
                                                 r"react-lazy 1\): cannot import module"):
        planners.make_backend(PlannerSettings(name="lazy"))


def test_module_factory_loads_and_its_answers_pass_through():
    b = planners.make_backend(PlannerSettings(name=REF))
    assert (b.name, b.latency_s, b.needs_bev, b.format_failures) == (REF, 0.2, False, 0)
    assert b.residuals(CTX, STATE) == [(-0.5 * j, 0.0) for j in range(1, 7)]
    assert b.reason == "helper" and b.inner.calls == 1  # the plug-in's own attributes are reachable


@pytest.mark.parametrize("factory, words", [
    ("make_nan", "finite"), ("make_short", "expected 6 (dx, dy) pairs, got 5"), ("make_text", "pairs"),
    ("make_raising_residuals", "residuals raised RuntimeError: planner crashed"),
])
def test_a_bad_answer_keeps_the_nominal_plan_and_counts_as_a_format_failure(factory, words, capsys):
    b = planners.make_backend(PlannerSettings(name=f"planner_plugin_helper:{factory}"))
    assert b.residuals(CTX, STATE) is None and b.format_failures == 1
    assert b.residuals(CTX, STATE) is None and b.format_failures == 2
    err = capsys.readouterr().err
    assert words in err and err.count("answer not used") == 1  # told once per episode


@pytest.mark.parametrize("name, words", [
    ("planner_plugin_helper:make_raises", "its factory raised RuntimeError: no model file"),
    ("planner_plugin_helper:make_not_a_backend", "returned object, not a planner backend: no residuals"),
    ("planner_plugin_helper:make_bad_latency", "latency_s must be a finite number of seconds >= 0, got nan"),
    ("planner_plugin_helper:no_such_factory", "module 'planner_plugin_helper' has no attribute 'no_such_factory'"),
    ("planner_plugin_helper:NOT_CALLABLE", "is not callable"),
    ("no_such_module_here:make", "cannot import module 'no_such_module_here': ModuleNotFoundError"),
])
def test_a_factory_that_is_missing_or_fails_is_refused_naming_the_plugin(name, words):
    with pytest.raises(loader.PluginError) as err:
        planners.make_backend(PlannerSettings(name=name))
    assert f"planner plug-in '{name}'" in str(err.value) and words in str(err.value)


def test_a_nested_factory_attribute_is_found():
    assert planners.make_backend(PlannerSettings(name="planner_plugin_helper:Nested.factory")).latency_s == 0.2


def test_a_scenario_file_may_not_name_code_but_may_name_a_registered_plugin(tmp_path, site):
    net = (ROOT / "sumo_networks" / "intersection" / "intersection.net.xml").as_posix()
    text = SCENARIO.read_text().replace("../sumo_networks/intersection/intersection.net.xml", net)
    bad = tmp_path / "shared.yaml"
    bad.write_text(text.replace("planner: {time_headway_s: 1.0}", f"planner: {{time_headway_s: 1.0, name: '{REF}'}}"))
    with pytest.raises(scenario.ScenarioError) as err:
        scenario.load(bad)
    msg = str(err.value)
    assert msg.startswith(f"{bad}: egos[0].planner.name: '{REF}' is a module:factory reference")
    assert "--planner" in msg and "study file" in msg
    with pytest.raises(scenario.ScenarioError, match=r"egos\[0\].planner.name: .* module:factory reference"):
        scenario.load(SCENARIO, [f"egos.0.planner.name={REF}"])  # --set edits the scenario: the same rule
    _dist(site, "react-fake-planner", "1.0", {"fake_stop": REF})
    plugins.refresh()
    good = tmp_path / "registered.yaml"
    good.write_text(text.replace("planner: {time_headway_s: 1.0}", "planner: {time_headway_s: 1.0, name: fake_stop}"))
    assert scenario.load(good).egos[0].planner.name == "fake_stop"
    # the command line and a study may name the reference
    assert compose.resolve_planners(scenario.load(SCENARIO), REF)["ego0"].name == REF


def test_a_study_file_may_name_plugins(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text(f"version: 1\nname: s\nscenarios: [{SCENARIO.stem}]\nseeds: \"0:1\"\n"
                 f"planners: [rule, \"{REF}\"]\nbaseline: nominal\n")
    assert spec.load(p).planners == ("rule", REF)
    with pytest.raises(spec.StudyError, match=r"planners: expected a non-empty list among nominal, .* or plug-ins as "
                                              r"module:factory, got \[\"teleport\"\]"):
        spec.load(p, planners=["teleport"])


def test_a_study_naming_a_missing_plugin_is_refused_before_anything_runs(tmp_path):
    from react_cosim.study import run as study_run

    p = tmp_path / "s.yaml"
    p.write_text(f"version: 1\nname: s\nscenarios: [{SCENARIO.stem}]\nseeds: \"0:1\"\n"
                 "planners: [\"no_such_plugin_module:make\"]\nbaseline: nominal\n")
    with pytest.raises(spec.StudyError, match=r"s.yaml: planners: planner plug-in 'no_such_plugin_module:make': "
                                              r"cannot import module 'no_such_plugin_module'"):
        study_run.run(spec.load(p), tmp_path / "out", jobs=1, quiet=True)
    assert not (tmp_path / "out").exists()


def _hash(planner: str) -> str:
    return compose.configure(scenario.load(SCENARIO), planner).config_hash


def test_the_config_hash_covers_the_plugins_name_and_version(site, tmp_path, monkeypatch):
    d = _dist(site, "react-fake-planner", "1.0", {"fake_stop": REF})
    plugins.refresh()
    models = compose.configure(scenario.load(SCENARIO), "fake_stop").identity["resolved"]["models"]
    assert list(models) == ["planner plug-in fake_stop"]
    assert models["planner plug-in fake_stop"].startswith(f"{REF} from react-fake-planner 1.0, sources ")
    first = _hash("fake_stop")
    (d / "METADATA").write_text("Metadata-Version: 2.1\nName: react-fake-planner\nVersion: 2.0\n")
    plugins.refresh()
    assert _hash("fake_stop") != first
    assert _hash("rule") == compose.Configuration.of(scenario.load(SCENARIO), compose.resolve_planners(
        scenario.load(SCENARIO), "rule"), models={}).config_hash  # a built-in planner's hash is as before

    # module:factory without a distribution: the module's __version__, else its source file's hash
    mod = tmp_path / "mods"
    mod.mkdir()
    monkeypatch.syspath_prepend(str(mod))

    def hash_of(source: str) -> str:
        (mod / "versioned_plugin.py").write_text(source)
        sys.modules.pop("versioned_plugin", None)
        return _hash("versioned_plugin:make")

    body = "from planner_plugin_helper import make_stop as make\n"
    v1, v2 = hash_of(f"__version__ = '1'\n{body}"), hash_of(f"__version__ = '2'\n{body}")
    assert v1 != v2 and v1 == hash_of(f"__version__ = '1'\n{body}")
    s1, s2 = hash_of(body), hash_of(body + "# changed\n")
    assert s1 != s2 and len({v1, v2, s1}) == 3
    assert loader.version("versioned_plugin:make").startswith("versioned_plugin:make sources ")


def test_an_edit_anywhere_in_the_plugins_package_changes_its_hash(tmp_path, monkeypatch):
    """An editable install keeps its version string while its code changes: the hash covers
    every source file of the plug-in's top-level package, not only the module named."""
    pkg = tmp_path / "mods" / "pkg_plugin"
    pkg.mkdir(parents=True)
    monkeypatch.syspath_prepend(str(tmp_path / "mods"))
    (pkg / "__init__.py").write_text("")
    (pkg / "entry.py").write_text("from planner_plugin_helper import make_stop as make\n")
    (pkg / "helper.py").write_text("X = 1\n")

    def version() -> str:
        for m in [m for m in sys.modules if m.startswith("pkg_plugin")]:
            sys.modules.pop(m)
        return loader.version("pkg_plugin.entry:make")

    first = version()
    (pkg / "helper.py").write_text("X = 2\n")
    assert version() != first


def test_a_study_records_the_plugins_version_among_its_inputs(site, tmp_path):
    """--resume compares these digests: a study whose plug-in changed version is refused."""
    from react_cosim.study import inputs

    d = _dist(site, "react-fake-planner", "1.0", {"fake_stop": REF})
    plugins.refresh()
    p = tmp_path / "s.yaml"
    p.write_text(f"version: 1\nname: s\nscenarios: [{SCENARIO.stem}]\nseeds: \"0:1\"\nplanners: [fake_stop]\n")
    (first,) = inputs.study_inputs(spec.load(p)).values()
    (d / "METADATA").write_text("Metadata-Version: 2.1\nName: react-fake-planner\nVersion: 1.1\n")
    plugins.refresh()
    (again,) = inputs.study_inputs(spec.load(p)).values()
    assert first["plugins"] and again["plugins"] != first["plugins"]
    assert {k: v for k, v in again.items() if k != "plugins"} == {k: v for k, v in first.items() if k != "plugins"}
    p.write_text(p.read_text().replace("[fake_stop]", "[rule]"))
    (builtin,) = inputs.study_inputs(spec.load(p)).values()
    assert builtin["plugins"] == "" and builtin["models"] == ""


def test_help_lists_the_plugins_found_with_distribution_and_version(tmp_path):
    site = tmp_path / "site"
    _dist(site, "react-fake-planner", "1.2.3", {"fake_stop": REF, "vlm": REF})
    env = {"PYTHONPATH": f"{site}:{HERE}", "PATH": "/usr/bin:/bin", "HF_HUB_OFFLINE": "1"}
    out = subprocess.run([sys.executable, "-m", "react_cosim.cli", "--help"], cwd=ROOT, capture_output=True,
                         text=True, timeout=120, env=env)
    assert out.returncode == 0, out.stderr
    text = " ".join(out.stdout.split())
    assert "planner plug-ins found (entry points react_cosim.planners): fake_stop (react-fake-planner 1.2.3)" in text
    assert "'vlm' is a built-in planner" in text
    run_help = subprocess.run([sys.executable, "-m", "react_cosim.cli", "run", "--help"], cwd=ROOT,
                              capture_output=True, text=True, timeout=120, env=env)
    assert "fake_stop(react-fake-planner1.2.3)" in "".join(run_help.stdout.split())  # wrapped at any hyphen
    bad = subprocess.run([sys.executable, "-m", "react_cosim.cli", "run", "--planner", "telepathy"], cwd=ROOT,
                         capture_output=True, text=True, timeout=120, env=env)
    assert bad.returncode == 2 and "invalid choice: 'telepathy' (choose from nominal" in bad.stderr
    assert "fake_stop, or a plug-in's module:factory" in bad.stderr


@pytest.mark.sumo
def test_an_episode_whose_plugin_answers_badly_drives_the_nominal_plan(capsys):
    sc = scenario.load(SCENARIO)

    def rows(planner):
        got = episode_rows(compose.compose_episode(compose.configure(sc, planner), 0).run())
        assert len(got) == 1 and got[0]["status"] == "ok"
        return got[0]

    nominal, bad = rows("nominal"), rows("planner_plugin_helper:make_nan")
    assert bad["planner_calls"] > 0 and bad["format_failures"] == bad["planner_calls"]
    same = {k for k in nominal if k not in ("planner", "planner_calls", "planner_active_steps", "format_failures")}
    assert {k: bad[k] for k in same} == {k: nominal[k] for k in same}  # every answer refused: the nominal drive
    assert "answer not used (residuals must be finite numbers" in capsys.readouterr().err


@pytest.mark.sumo
def test_a_spawned_ego_imports_the_factory_itself(tmp_path):
    """react-cosim run without --in-process: the ego's own process imports the module:factory (only
    the name travels); the plug-in's braking shows in its rows."""
    env = {"PYTHONPATH": str(HERE), "PATH": "/usr/bin:/bin", "HF_HUB_OFFLINE": "1"}
    out = subprocess.run([sys.executable, "-m", "react_cosim.cli", "run", SCENARIO.stem, "--planner", REF, "--seeds",
                          "0", "--quiet", "--out", tmp_path / "run"], cwd=ROOT, capture_output=True, text=True,
                         timeout=300, env=env)
    assert out.returncode == 0, out.stderr[-2000:]
    with open(tmp_path / "run" / "episodes.csv", newline="") as f:
        (row,) = list(csv.DictReader(f))
    assert row["planner"] == REF and row["status"] == "ok" and int(row["planner_calls"]) > 0
    assert row["format_failures"] == "0" and math.isfinite(float(row["min_clearance_m"]))
