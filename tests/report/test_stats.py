"""Paired statistics: the score interval of the collision-rate ratio against cases worked by hand
and the edge cases the bootstrap got wrong (issue: studies), the exact McNemar test, Wilson."""
import math

import pytest

from react_cosim.report import metrics, stats
from react_cosim.report.stats import PairedCounts


def test_score_statistic_at_ratio_one_is_mcnemars():
    """At theta = 1 the Tang-Tang-Chan statistic reduces to McNemar's (b - c) / sqrt(b + c)."""
    for t in [PairedCounts(1, 1, 7, 12), PairedCounts(4, 9, 2, 30), PairedCounts(0, 3, 5, 0)]:
        b, c = t.planner_only, t.baseline_only
        assert stats.rr_score(t, 1.0) == pytest.approx((b - c) / math.sqrt(b + c), rel=1e-12)


def test_interval_ends_are_where_the_score_test_stops_rejecting():
    # The airway hyper-responsiveness pairs of Fagerland, Lydersen and Laake (2014, Statistics in
    # Medicine 33:2850, Table II); their Table VI gives Tang's asymptotic score interval for the ratio
    # of the paired proportions as (0.065, 0.907) (as cited in the validation of the ratesci SAS macros).
    t = PairedCounts(1, 1, 7, 12)
    lo, hi = stats.rr_score_interval(t)
    assert lo < 2 / 8 < hi                      # contains RR = (1 + 1) / (1 + 7)
    assert stats.rr_score(t, lo) == pytest.approx(stats.Z95, abs=1e-6)
    assert stats.rr_score(t, hi) == pytest.approx(-stats.Z95, abs=1e-6)
    assert (round(lo, 3), round(hi, 3)) == (0.065, 0.907)   # the published figure
    assert (round(lo, 4), round(hi, 4)) == (0.0653, 0.9069)  # and ours to four places


def test_stratified_score_with_one_stratum_is_tang_tang_chan():
    t = PairedCounts(1, 1, 7, 12)
    for theta in (0.1, 0.25, 0.9, 1.0, 3.0):
        assert stats.rr_score_stratified([t], theta) == stats.rr_score(t, theta)
    assert stats.rr_score_interval([t]) == stats.rr_score_interval(t)


def test_identical_strata_give_the_interval_of_the_summed_table():
    """k copies of one table: numerators and variances scale by k, as for the table of k-fold counts."""
    t = PairedCounts(2, 1, 9, 8)
    strat = stats.rr_score_interval([t, t, t])
    summed = stats.rr_score_interval(PairedCounts(6, 3, 27, 24))
    assert strat == pytest.approx(summed, rel=1e-9)


def test_stratified_interval_centres_on_the_ratio_of_sums_and_differs_from_pooling():
    """Two scenarios with very different baseline rates: the score is zero at the ratio of sums,
    the stratified statistic at theta = 1 is McNemar's on the summed discordant pairs, and the
    interval differs from the one that treats the pooled pairs as one sample."""
    hard, easy = PairedCounts(1, 0, 18, 1), PairedCounts(0, 1, 1, 18)
    ratio = (1 + 0 + 0 + 1) / (1 + 18 + 0 + 1)
    assert stats.rr_score_stratified([hard, easy], ratio) == pytest.approx(0.0, abs=1e-12)
    assert stats.rr_score_stratified([hard, easy], 1.0) == pytest.approx((1 - 19) / math.sqrt(20), rel=1e-12)
    lo, hi = stats.rr_score_interval([hard, easy])
    assert lo < ratio < hi
    assert stats.rr_score_stratified([hard, easy], lo) == pytest.approx(stats.Z95, abs=1e-6)
    assert (lo, hi) != pytest.approx(stats.rr_score_interval(hard + easy), rel=1e-3)


def test_crr_summary_of_strata_reports_sums():
    hard, easy = PairedCounts(1, 0, 18, 1), PairedCounts(0, 1, 1, 18)
    s = stats.crr_summary([hard, easy])
    assert s["pairs"] == 40 and s["baseline_collisions"] == 20 and s["planner_collisions"] == 2
    assert s["crr"] == pytest.approx(0.9) and s["discordant"] == [1, 19]
    assert s["crr_ci95"][0] < 0.9 < s["crr_ci95"][1] <= 1.0


def test_never_colliding_planner_is_not_a_point_interval():
    """0/20 against 17/20: the bootstrap said [1.0, 1.0]; the score interval's lower end is about 0.77."""
    s = stats.crr_summary(PairedCounts(0, 0, 17, 3))
    assert s["crr"] == 1.0 and s["crr_ci95"][1] == 1.0
    assert 0.7 < s["crr_ci95"][0] < 0.9
    assert "crr_note" not in s and s["mcnemar_p"] == pytest.approx(2 / 2 ** 17)


def test_three_seeds_with_one_baseline_collision_is_wide_with_a_note():
    s = stats.crr_summary(PairedCounts(0, 0, 1, 2))
    lo, hi = s["crr_ci95"]
    assert hi == 1.0 and (lo is None or lo < -1.0)
    assert "too few baseline collisions (1 of 3 pairs)" in s["crr_note"]


def test_no_baseline_collision_and_no_collision_at_all():
    s = stats.crr_summary(PairedCounts(0, 2, 0, 8))
    assert s["crr"] is None and s["crr_ci95"] is None and "undefined" in s["crr_note"]
    assert stats.rr_score_interval(PairedCounts(0, 0, 0, 5)) is None


def test_planner_worse_than_baseline_gives_a_negative_crr_with_a_finite_interval():
    s = stats.crr_summary(PairedCounts(1, 12, 1, 6))  # 13 of 20 against 2 of 20
    lo, hi = s["crr_ci95"]
    assert s["crr"] == -5.5 and lo < -5.5 < hi < 0.0  # significantly worse: the whole interval below 0
    assert s["mcnemar_p"] < 0.01


def test_mcnemar_exact_by_hand():
    assert stats.mcnemar_exact(PairedCounts(5, 1, 7, 10)) == pytest.approx(2 * (1 + 8) / 2 ** 8)
    assert stats.mcnemar_exact(PairedCounts(5, 3, 3, 10)) == 1.0
    assert stats.mcnemar_exact(PairedCounts(5, 0, 0, 10)) == 1.0


def test_wilson_matches_the_run_summary_interval():
    assert stats.wilson(0, 0) is None
    for k, n in [(0, 20), (3, 10), (20, 20)]:
        assert stats.wilson(k, n) == pytest.approx(metrics.wilson_interval(k, n), abs=1e-3)
    lo, hi = stats.wilson(0, 20)
    assert lo == 0.0 and hi == pytest.approx(0.1611, abs=1e-4)  # the classic 0/20 Wilson upper end


@pytest.mark.parametrize(("dof", "table"), [(1, 12.706), (2, 4.303), (3, 3.182), (4, 2.776), (5, 2.571), (10, 2.228),
                                            (19, 2.093), (30, 2.042), (120, 1.980)])
def test_t_quantile_matches_the_tables(dof, table):
    assert stats.t_quantile(0.975, dof) == pytest.approx(table, abs=0.004 if dof == 3 else 0.001)


def test_mean_interval_by_hand():
    """[1, 2, 3, 4]: mean 2.5, sd sqrt(5/3), t(0.975, 3) = 3.182: 2.5 -+ 3.182 * 1.291 / 2."""
    mean, (lo, hi) = stats.mean_ci([1.0, 2.0, 3.0, 4.0])
    assert mean == 2.5
    assert lo == pytest.approx(2.5 - 3.182 * math.sqrt(5 / 3) / 2, abs=0.005)
    assert hi == pytest.approx(2.5 + 3.182 * math.sqrt(5 / 3) / 2, abs=0.005)
    assert stats.mean_ci([7.0]) == (7.0, None) and stats.mean_ci([]) is None


def test_travel_time_cost_only_on_pairs_where_neither_collided():
    def row(collided, travel="", progress="100"):
        return {"collided": str(collided), "travel_time_s": travel, "progress_m": progress}

    pairs = [(row(0, "110"), row(0, "100")),        # both arrived: 110 / 100 - 1
             (row(0, "", "80"), row(0, "", "100")),  # neither arrived: 100 / 80 - 1
             (row(1, "90"), row(0, "100")),          # planner collided: left out
             (row(0, "90"), row(1, "100"))]          # baseline collided: left out
    assert metrics.travel_time_costs(pairs) == pytest.approx([0.1, 0.25])
