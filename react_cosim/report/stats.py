"""Paired statistics of collision outcomes (pure, standard library).

A paired comparison counts, over the same seeds (and egos), the four outcomes of (planner,
baseline): ``a`` both collide, ``b`` only the planner, ``c`` only the baseline, ``d`` neither.
The collision-rate ratio is ``RR = p_planner / p_baseline = (a + b) / (a + c)`` and the
collision-rate reduction ``CRR = 1 - RR`` (paper ``eq:crr``).

* ``rr_score_interval``: the asymptotic score interval of Tang, Tang and Chan (2003, Statistics
  in Medicine 22:3219, "On tests of equivalence via non-unity relative risk for matched-pair
  design") for the ratio of two correlated proportions: the set of ratios ``theta`` that the score
  test of ``p_planner = theta * p_baseline`` does not reject, with the constrained maximum
  likelihood estimate of the discordant cell in closed form. Unlike a bootstrap it stays honest at
  the edges: a planner that never collides gets a finite upper end of RR (a CRR below 1), and a
  table with too few baseline collisions gets an unbounded end instead of a point.
* ``rr_score_stratified``: a test of a ratio common to independent strata (the scenarios pooled
  into a family): the strata's Tang-Tang-Chan numerators and null variances summed, each
  stratum with its own constrained estimate, so that scenarios with different baseline rates
  are not treated as one sample. It is an unweighted (Mantel-Haenszel-like) sum, not the
  efficient weighted score test; its root is the ratio of sums, one stratum gives Tang-Tang-
  Chan, and at ratio 1 it is McNemar's test on the summed pairs. When the ratio differs between
  scenarios, the interval is for the collision-weighted average ratio; with few seeds per
  scenario each stratum's nuisance estimate is rough.
* ``mcnemar_exact``: the exact (binomial) McNemar test on the discordant pairs.
* ``wilson``: the Wilson score interval of one proportion.
* ``mean_ci``: a mean with its Student-t interval (travel-time cost), or for a bounded quantity
  (minimum clearance, alert lead time: >= 0) its seeded percentile-bootstrap interval, inside the bound.
* ``paired_ratio_ci``: the seeded paired bootstrap interval of a ratio of two paired sums (the
  headroom-normalised CRR: the planner's collisions avoided over the ``alert_oracle``'s, per
  seed), its undefined resamples counted, not dropped.
* ``format_p``: a p-value as a table shows it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from statistics import NormalDist

Z95 = NormalDist().inv_cdf(0.975)
THETA_LO, THETA_HI = 1e-9, 1e9  # the search range of the ratio (beyond: unbounded)
FEW_BASELINE_COLLISIONS = 5    # below this many baseline collisions an interval is not informative


@dataclass(frozen=True)
class PairedCounts:
    """Outcomes of paired episodes: both collide, planner only, baseline only, neither."""

    both: int
    planner_only: int
    baseline_only: int
    neither: int

    @property
    def n(self) -> int:
        """Number of pairs."""
        return self.both + self.planner_only + self.baseline_only + self.neither

    @classmethod
    def from_outcomes(cls, pairs: list[tuple[bool, bool]]) -> "PairedCounts":
        """From ``(planner collided, baseline collided)`` per pair."""
        a = sum(1 for p, q in pairs if p and q)
        b = sum(1 for p, q in pairs if p and not q)
        c = sum(1 for p, q in pairs if q and not p)
        return cls(a, b, c, len(pairs) - a - b - c)

    def __add__(self, other: "PairedCounts") -> "PairedCounts":
        return PairedCounts(self.both + other.both, self.planner_only + other.planner_only,
                            self.baseline_only + other.baseline_only, self.neither + other.neither)


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float] | None:
    """Wilson score interval of the proportion k/n (None for n = 0)."""
    if n <= 0:
        return None
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (0.0 if k == 0 else max(0.0, centre - half)), (1.0 if k == n else min(1.0, centre + half))


def _score_parts(t: PairedCounts, theta: float) -> tuple[float, float]:
    """The Tang-Tang-Chan score of ``H0: p_planner = theta * p_baseline`` for one table, in counts:
    its numerator ``(a + b) - theta (a + c)`` and that numerator's variance under H0, with the
    constrained maximum likelihood estimate of P(baseline only) in closed form."""
    a, b, c, n = t.both, t.planner_only, t.baseline_only, t.n
    s = (a + b) - (a + c) * theta
    if n == 0 or a + b + c == 0:
        return 0.0, 0.0
    big_a = n * (1.0 + theta)
    big_b = (a + c) * theta * theta - (a + b + 2 * c)
    big_c = c * (1.0 - theta) * (a + b + c) / n
    disc = max(0.0, big_b * big_b - 4.0 * big_a * big_c)
    q21 = max(0.0, (-big_b + math.sqrt(disc)) / (2.0 * big_a))  # constrained MLE of P(baseline only)
    return s, max(0.0, n * (1.0 + theta) * q21 + (a + b + c) * (theta - 1.0))


def rr_score_stratified(tables: list[PairedCounts], theta: float) -> float:
    """The score statistic of a common ratio ``theta`` over independent strata (scenarios): the
    sum of the strata's numerators over the square root of the sum of their variances, each
    stratum with its own nuisance estimate. One stratum gives Tang-Tang-Chan's statistic.
    Positive when the planner's observed collisions exceed theta times the baseline's."""
    s = var = 0.0
    for t in tables:
        si, vi = _score_parts(t, theta)
        s += si
        var += vi
    if s == 0:
        return 0.0
    if var <= 0:
        return math.copysign(math.inf, s)
    return s / math.sqrt(var)


def rr_score(t: PairedCounts, theta: float) -> float:
    """Tang-Tang-Chan score statistic of ``H0: p_planner = theta * p_baseline`` (theta > 0).
    Positive when the planner's observed rate exceeds theta times the baseline's."""
    return rr_score_stratified([t], theta)


def _root(tables: list[PairedCounts], target: float, lo: float, hi: float) -> float:
    """theta in [lo, hi] with the score = target, by bisection on log(theta) (the score falls with theta)."""
    llo, lhi = math.log(lo), math.log(hi)
    for _ in range(200):
        mid = 0.5 * (llo + lhi)
        if rr_score_stratified(tables, math.exp(mid)) > target:
            llo = mid
        else:
            lhi = mid
    return math.exp(0.5 * (llo + lhi))


def rr_score_interval(t: PairedCounts | list[PairedCounts], z: float = Z95) -> tuple[float, float] | None:
    """The score interval of RR = p_planner / p_baseline, for one table or for a common ratio over
    strata (a list of tables); an end that the data do not bound is 0 or ``inf``. None without
    pairs or when no episode collided at all."""
    tables = [t] if isinstance(t, PairedCounts) else list(t)
    total = sum(tables, PairedCounts(0, 0, 0, 0))
    if total.n == 0 or total.both + total.planner_only + total.baseline_only == 0:
        return None
    lo = 0.0 if rr_score_stratified(tables, THETA_LO) <= z else _root(tables, z, THETA_LO, THETA_HI)
    hi = math.inf if rr_score_stratified(tables, THETA_HI) >= -z else _root(tables, -z, THETA_LO, THETA_HI)
    return lo, hi


def t_quantile(p: float, dof: int) -> float:
    """The ``p`` quantile (0.5 < p < 1) of Student's t with ``dof`` degrees of freedom: exact for
    1 and 2, else the Cornish-Fisher series of Abramowitz and Stegun 26.7.5. At p = 0.975 (the
    only level used here) it is within 0.004 of the tables at dof 3 and 0.001 from dof 4; far
    in the tail at small dof it is much worse (0.05 at p = 0.995, dof 3)."""
    if dof == 1:
        return math.tan(math.pi * (p - 0.5))
    if dof == 2:
        return (2.0 * p - 1.0) * math.sqrt(2.0 / (4.0 * p * (1.0 - p)))
    z = NormalDist().inv_cdf(p)
    v = float(dof)
    return (z + (z ** 3 + z) / (4 * v) + (5 * z ** 5 + 16 * z ** 3 + 3 * z) / (96 * v ** 2)
            + (3 * z ** 7 + 19 * z ** 5 + 17 * z ** 3 - 15 * z) / (384 * v ** 3)
            + (79 * z ** 9 + 776 * z ** 7 + 1482 * z ** 5 - 1920 * z ** 3 - 945 * z) / (92160 * v ** 4))


BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 0


def mean_ci(values: list[float], lower: float | None = None) -> tuple[float, list[float] | None] | None:
    """``(mean, [lo, hi])``: the mean and its 95% interval (None for fewer than 2 values); None
    without values. The interval is Student-t, or with ``lower`` (a bound no value goes below, such
    as 0 m for a clearance) the percentile bootstrap of the mean (``BOOTSTRAP_RESAMPLES`` resamples
    drawn with a fixed seed, so the same values give the same interval), which stays inside the
    values' range and so respects the bound where a t interval can cross it."""
    n = len(values)
    if n == 0:
        return None
    mean = math.fsum(values) / n
    if n < 2:
        return mean, None
    if lower is not None:
        return mean, _bootstrap_mean_ci(values)
    sd = math.sqrt(math.fsum((x - mean) ** 2 for x in values) / (n - 1))
    half = t_quantile(0.975, n - 1) * sd / math.sqrt(n)
    return mean, [mean - half, mean + half]


def _bootstrap_mean_ci(values: list[float]) -> list[float]:
    """The 2.5th and 97.5th percentiles of the means of ``BOOTSTRAP_RESAMPLES`` seeded resamples."""
    from react_cosim.world import seeds  # noqa: PLC0415 - the module stays numpy-free until a bootstrap

    rng = seeds.bootstrap_rng(BOOTSTRAP_SEED)
    n = len(values)
    means = sorted(math.fsum(rng.choices(values, k=n)) / n for _ in range(BOOTSTRAP_RESAMPLES))
    lo = means[int(0.025 * (BOOTSTRAP_RESAMPLES - 1))]
    hi = means[int(math.ceil(0.975 * (BOOTSTRAP_RESAMPLES - 1)))]
    return [max(lo, min(values)), min(hi, max(values))]


def format_p(p) -> str:
    """A p-value for a table: three decimals, ``< 0.001`` below that; '' for none."""
    if p is None or p == "":
        return ""
    p = float(p)
    return "< 0.001" if p < 0.001 else f"{p:.3f}"


def format_ci(ci) -> str:
    """``[lo, hi]`` with two decimals (``-inf`` for an unbounded lower end); '' for none."""
    if not ci:
        return ""
    return f"[{'-inf' if ci[0] is None else f'{ci[0]:.2f}'}, {ci[1]:.2f}]"


def mcnemar_exact(t: PairedCounts) -> float:
    """Two-sided exact McNemar p-value: the discordant pairs against Binomial(b + c, 1/2)."""
    m = t.planner_only + t.baseline_only
    if m == 0:
        return 1.0
    k = min(t.planner_only, t.baseline_only)
    tail = sum(math.comb(m, i) for i in range(k + 1)) / 2.0 ** m
    return min(1.0, 2.0 * tail)


def crr_summary(t: PairedCounts | list[PairedCounts], z: float = Z95) -> dict:
    """CRR with its 95% score interval (from RR's), the McNemar p-value (6 significant digits)
    and a note when the baseline collided too rarely for the interval to say much. An end the
    data do not bound would be None (with a baseline collision, RR's upper end is always finite).

    Given a list of tables (strata, e.g. the scenarios of a family), CRR is the ratio of sums
    ``1 - sum(planner collisions) / sum(baseline collisions)`` and the interval is the stratified
    score interval of a common ratio; the McNemar test is on the summed discordant pairs."""
    strata = [t] if isinstance(t, PairedCounts) else list(t)
    t = sum(strata, PairedCounts(0, 0, 0, 0))
    base, plan = t.both + t.baseline_only, t.both + t.planner_only
    out: dict = {"pairs": t.n, "baseline_collisions": base, "planner_collisions": plan,
                 "discordant": [t.planner_only, t.baseline_only], "mcnemar_p": float(f"{mcnemar_exact(t):.6g}")}
    if base == 0:
        out.update(crr=None, crr_ci95=None, crr_note="no baseline collision: CRR is undefined")
        return out
    out["crr"] = round(1.0 - plan / base, 6)
    rr = rr_score_interval(strata, z)
    lo = None if rr is None or math.isinf(rr[1]) else round(1.0 - rr[1], 6)
    hi = None if rr is None else round(1.0 - rr[0], 6)
    out["crr_ci95"] = [lo, hi]
    if base < FEW_BASELINE_COLLISIONS:
        out["crr_note"] = (f"too few baseline collisions ({base} of {t.n} pairs) for an informative interval; "
                           "run more seeds")
    return out


def paired_ratio_ci(x: list[float], y: list[float], resamples: int = BOOTSTRAP_RESAMPLES,
                    seed: int = BOOTSTRAP_SEED) -> tuple[float | None, list[float] | None, str]:
    """``(ratio, [lo, hi], note)`` of sum(x) / sum(y) over pairs ``(x_i, y_i)`` (the same seed):
    the paired percentile bootstrap over the pairs (DESIGN.md section 8), ``resamples`` resamples
    of the pairs with replacement drawn with a fixed ``seed`` (the same values give the same
    interval). A resample whose sum(y) is 0 has no ratio: it is counted, never dropped, and lies
    beyond both ends (as -inf at the lower, +inf at the upper), so it widens the interval, and
    an end it reaches is unbounded (None below, ``inf`` above); the note says in what share of
    resamples the ratio was undefined. The ratio is None when sum(y) = 0; no interval for fewer
    than 2 pairs, nor where x = c y on every pair: then every resample gives c, a point that no
    seed bounds (a planner that matches ``alert_oracle``, or nominal, on every seed)."""
    n = len(x)
    if n != len(y):
        raise ValueError(f"paired_ratio_ci: {n} x values against {len(y)} y values")
    sy = math.fsum(y)
    if n == 0 or sy == 0:
        return None, None, "the denominator is 0: undefined"
    ratio = math.fsum(x) / sy
    if n < 2:
        return ratio, None, "one pair: no interval"
    if all(abs(a - ratio * b) < 1e-12 for a, b in zip(x, y)):
        return ratio, None, (f"no interval: every seed gives the ratio {ratio:.2f} (no seed differs from it), so every "
                             "resample does; the seeds do not bound it: run more seeds")
    return ratio, *_bootstrap_ratio_ci(x, y, resamples, seed)


def _bootstrap_ratio_ci(x: list[float], y: list[float], resamples: int, seed: int) -> tuple[list, str]:
    """The percentile interval of sum(x*) / sum(y*) over seeded resamples of the pairs, every
    undefined resample (sum(y*) = 0) counted beyond both ends; and the note on them."""
    from react_cosim.world import seeds  # noqa: PLC0415 - the module stays numpy-free until a bootstrap

    rng = seeds.bootstrap_rng(seed)
    n, idx = len(x), range(len(x))
    ratios, undefined = [], 0
    for _ in range(resamples):
        pick = rng.choices(idx, k=n)
        den = math.fsum(y[i] for i in pick)
        if den == 0:
            undefined += 1
        else:
            ratios.append(math.fsum(x[i] for i in pick) / den)
    ratios.sort()
    k_lo, k_hi = int(0.025 * (resamples - 1)), int(math.ceil(0.975 * (resamples - 1)))
    lo = ratios[k_lo - undefined] if k_lo >= undefined else None  # undefined resamples first: as -inf
    hi = ratios[k_hi] if k_hi < len(ratios) else math.inf          # ... and last: as +inf
    note = ""
    if undefined:
        note = (f"undefined in {100.0 * undefined / resamples:.1f}% of {resamples} resamples (no headroom in them), "
                "counted beyond both ends of the interval")
    return [lo, hi], note
