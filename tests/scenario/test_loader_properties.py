"""Property-based tests of the scenario loader: mutate the parsed tree of each packaged scenario
(delete, add, retype, extreme and non-finite values, broken references) and require that every
mutant either validates or is refused with ScenarioError naming the file, never another
exception; mutants that validate also run a short episode without one (hypothesis, derandomized)."""
import copy
import math
from pathlib import Path

import pytest
import yaml
from conftest import ROOT, SCENARIOS
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from react_cosim import scenario
from react_cosim.orchestrate.compose import compose_episode, configure

TREES = {p.name: yaml.safe_load(p.read_text()) for p in SCENARIOS}
NETWORKS = str(ROOT / "sumo_networks") + "/"
ODD_VALUES = [None, True, 0, -1, 1, 10**30, -10**30, 1e308, -1e308, float("nan"), float("inf"), float("-inf"), 0.5,
              "", "x", "edge_that_is_not_there", "../../etc", "10:20", [], [1, 2], {}, {"a": 1}, [[[[]]]], "y" * 500]


def _paths(node, prefix=()):
    """Every path into the tree: mapping keys and list indices."""
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


def _mutate(tree, path, op, value):
    value = copy.deepcopy(value)  # a later mutation must never change the shared ODD_VALUES
    parent = tree
    for part in path[:-1]:
        parent = parent[part]
    last = path[-1]
    if op == "delete":
        del parent[last]
    elif op == "add" and isinstance(parent[last], dict):
        parent[last]["unexpected_key"] = value
    elif op == "add" and isinstance(parent[last], list):
        parent[last].append(value)
    else:
        parent[last] = value


@st.composite
def mutants(draw):
    name = draw(st.sampled_from(sorted(TREES)))
    tree = copy.deepcopy(TREES[name])
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p in _paths(tree) if p]
        path = draw(st.sampled_from(paths))
        op = draw(st.sampled_from(["delete", "add", "set", "set", "set"]))
        value = draw(st.one_of(st.sampled_from(ODD_VALUES), st.floats(allow_nan=True, allow_infinity=True),
                               st.integers(-10**6, 10**6), st.text(max_size=8)))
        _mutate(tree, path, op, value)
    return name, tree


def _write(tmp_path_factory, tree) -> Path:
    text = yaml.safe_dump(tree, sort_keys=False, allow_unicode=True).replace("../sumo_networks/", NETWORKS)
    path = tmp_path_factory.mktemp("mutant") / "mutant.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def _load(path):
    try:
        return scenario.load(path)
    except scenario.ScenarioError as exc:
        assert exc.problems and str(path) in str(exc)
        assert all(len(p) < 2000 for p in exc.problems)
        return None


@settings(max_examples=2000, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(mutants())
def test_every_mutant_validates_or_is_refused_cleanly(tmp_path_factory, case):
    _, tree = case
    _load(_write(tmp_path_factory, tree))


@pytest.mark.sumo
@settings(max_examples=30, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture, HealthCheck.filter_too_much])
@given(mutants())
def test_mutants_that_validate_also_run(tmp_path_factory, case):
    _, tree = case
    if isinstance(tree, dict) and isinstance(tree.get("duration_s"), (int, float)) and not isinstance(tree["duration_s"], bool) \
            and math.isfinite(tree["duration_s"]):
        tree["duration_s"] = min(max(tree["duration_s"], 1.0), 4.0)  # a short episode
    sc = _load(_write(tmp_path_factory, tree))
    assume(sc is not None)  # 30 mutants that validate
    result = compose_episode(configure(sc), 0).run()
    assert result.status == "ok" and result.sim_time_s <= sc.duration_s + 1e-6
