"""The driving score (``report.score``) on hand-made rows: each term, the undefined cases, and the
pairing with the oracle's and the nominal run's rows."""
import pytest

from react_cosim.report import score


def row(planner="rule", seed=0, collided=0, at_fault="", induced="", low_ttc="0.00", decel="2.00", jerk="1.00",
        progress="100.0", status="ok", **kw):
    return {"scenario": "sc", "seed": str(seed), "ego_id": "ego0", "planner": planner, "status": status,
            "collided": str(collided), "at_fault": at_fault, "braking_induced": induced, "low_ttc_time_s": low_ttc,
            "max_decel_mps2": decel, "peak_jerk_mps3": jerk, "progress_m": progress, **kw}


def test_a_clean_episode_that_matches_the_oracle_scores_one():
    s = score.score(row(), row("oracle"))
    assert (s["nc"], s["ttc"], s["ep"], s["c"], s["score"]) == (1.0, 1.0, 1.0, 1.0, 1.0)


@pytest.mark.parametrize("fault, induced, nc", [("1", "0", 0.0), ("0", "1", 0.0), ("0", "0", 0.5), ("1", "1", 0.0)])
def test_no_collision_term(fault, induced, nc):
    assert score.no_collision(row(collided=1, at_fault=fault, induced=induced)) == nc


def test_the_weights_are_five_five_two_over_twelve():
    oracle = row("oracle", progress="200.0")
    s = score.score(row(low_ttc="0.40", progress="100.0"), oracle)  # TTC 0, EP 0.5, C 1
    assert s["score"] == pytest.approx((5 * 0 + 5 * 0.5 + 2 * 1) / 12)
    s = score.score(row(decel="4.10", collided=1, at_fault="0", induced="0"), oracle)  # NC 1/2, TTC 1, EP 0.5, C 0
    assert s["score"] == pytest.approx(0.5 * (5 + 2.5 + 0) / 12)
    assert score.score(row(collided=1, at_fault="1", induced="0"), oracle)["score"] == 0.0


def test_comfort_thresholds_are_nuplans():
    assert score.comfort(row(decel="4.05", jerk="4.13")) == 1.0
    assert score.comfort(row(decel="4.06")) == 0.0
    assert score.comfort(row(jerk="4.14")) == 0.0


def test_progress_is_capped_at_one_and_one_where_the_oracle_stood():
    assert score.ego_progress(row(progress="300.0"), row("oracle", progress="200.0")) == 1.0
    assert score.ego_progress(row(progress="0.0"), row("oracle", progress="2.0")) == 1.0
    assert score.ego_progress(row(progress="50.0"), row("oracle", progress="200.0")) == 0.25


def test_without_an_oracle_row_the_score_is_undefined_and_says_so():
    s = score.score(row(), None)
    assert s["score"] is None and s["ep"] is None and "no oracle row" in s["score_note"]
    s = score.score(row(status="failed", collided=""), row("oracle"))
    assert s["score"] is None and s["score_note"] == "the episode did not finish"


def test_score_rows_pair_by_seed_and_give_the_nominal_progress_ratio():
    rows = [row("nominal", 0, progress="80.0"), row("nominal", 1, progress="100.0"), row("oracle", 0, progress="160.0"),
            row("rule", 0, progress="120.0"), row("rule", 1, progress="50.0")]
    out = {(r["planner"], r["seed"]): r for r in score.score_rows(rows)}
    assert out[("rule", "0")]["ep"] == 0.75 and out[("rule", "0")]["progress_ratio_nominal"] == 1.5
    assert out[("rule", "1")]["score"] is None and out[("rule", "1")]["progress_ratio_nominal"] == 0.5
    assert out[("oracle", "0")]["score"] == 1.0


def test_typed_rows_score_as_text_rows_do():
    typed = {"scenario_file": "sc", "variant": "v", "seed": 0, "ego_id": "ego0", "planner": "rule", "status": "ok",
             "collided": True, "at_fault": False, "braking_induced": False, "low_ttc_time_s": 0.0,
             "max_decel_mps2": 3.0, "peak_jerk_mps3": 2.0, "progress_m": 100.0}
    s = score.score(typed, {**typed, "planner": "oracle", "collided": False})
    assert s["nc"] == 0.5 and s["score"] == pytest.approx(0.5)


def test_an_unclassified_collision_is_any_other_collision():
    """A collision without a fault (its parties were gone when it was registered) is NC = 1/2, not
    dropped from the mean (which would push it up)."""
    unclassified = row(collided=1, at_fault="", induced="", low_ttc="0.30")
    assert score.unclassified(unclassified) and not score.unclassified(row(collided=1, at_fault="0", induced="0"))
    s = score.score(unclassified, row("oracle"))
    assert s["nc"] == 0.5 and s["score"] == pytest.approx(0.5 * (0 + 5 + 2) / 12) and s["score_note"] == ""


def test_one_pairing_key_for_every_table():
    """A missing, None or empty variant pair alike (the study's typed rows and a run's text rows)."""
    base = row(seed=3)
    assert score.row_key(base) == ("sc", "", 3, "ego0")
    assert score.row_key({**base, "variant": None}) == score.row_key({**base, "variant": ""}) == score.row_key(base)
    assert score.row_key({**base, "scenario_file": "a.yaml", "variant": "v"}) == ("a.yaml", "v", 3, "ego0")
    assert score.row_key(base) == score.stratum_key(base) + score.pair_key(base)
