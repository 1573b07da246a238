"""Monte Carlo against any pilot's own prediction."""

from types import SimpleNamespace

import numpy as np
import pytest

from simpilot.montecarlo import AGREES, DISAGREES, UNDECIDED, ScoreCheck, montecarlo, report
from simpilot.prediction import Prediction


def test_the_crossover_pilot_has_its_prediction_columns(small):
    """40 replicas on the filtered-noise K/s task: the exact discrete-loop statistics lie in the 99 %
    band of the Monte Carlo, and the continuous-time loop within 3 % of the discrete one (the adapted channel
    crosses over at 4.8 rad/s with a 35 deg margin: sampling's half-tick lag makes the gap 2.2 % in sigma_e)."""
    rep = montecarlo(small, "crossover", 40, seed=2, window_s=20.48)
    assert rep.prediction.model == "crossover-model loop in continuous time (exact delays)"
    for c in rep.checks:
        assert c.discrete == pytest.approx(c.mc, rel=3 * (c.mc_high - c.mc_low) / c.mc / 2), c
        assert c.continuous == pytest.approx(c.discrete, rel=0.03), c


def test_a_zero_prediction_agrees_only_with_zero():
    assert ScoreCheck("u", 0.0, 0.0, 0.0, 0.0, 0.0).against(0.0, 0.02) == AGREES
    assert ScoreCheck("u", 0.0, 0.0, 0.1, 0.05, 0.15).against(0.0, 0.02) == DISAGREES
    assert ScoreCheck("u", 0.0, 0.0, 0.1, 0.0, 0.15).against(0.0, 0.02) == UNDECIDED
    assert ScoreCheck("u", 0.0, 0.0, 0.0, 0.0, 0.0).difference(0.0) is None
    assert ScoreCheck("e", 1.0, None, 1.01, 0.9, 1.2).difference(1.0) == pytest.approx(0.01)


def test_the_verdict_goes_through_the_simulated_loop_only_within_bounds():
    """MC 2.3 % above the model but with the exact discrete loop (itself 1.8 % above the model): agrees; the
    same MC when the discretisation gap exceeds the tolerance, or the MC misses the discrete loop: does not."""
    assert ScoreCheck("d", 1.0, 1.018, 1.023, 1.015, 1.031).verdict(0.02) == AGREES
    assert ScoreCheck("d", 1.0, 1.03, 1.033, 1.025, 1.041).verdict(0.02) == DISAGREES
    assert ScoreCheck("d", 1.0, 1.018, 1.06, 1.05, 1.07).verdict(0.02) == DISAGREES
    assert ScoreCheck("d", 1.0, None, 1.023, 1.015, 1.031).verdict(0.02) == DISAGREES
    assert ScoreCheck("d", None, None, 1.0, 0.9, 1.1).verdict(0.02) is None


def test_an_interval_wider_than_the_tolerance_band_is_undecided_never_agrees():
    """The prediction in a CI wider than 2 x tolerance x prediction: undecided (some value in the CI lies beyond
    the tolerance), and the replicas that would decide it follow the Student-t interval's 1/sqrt(n)."""
    rng = np.random.default_rng(0)
    rms = np.sqrt(rng.chisquare(20, 30) / 20)  # replicas' RMS scores, mean square ~1 +- 0.32
    check = report_check(rms, prediction=1.0)
    assert check.mc_low <= 1.0 <= check.mc_high and check.mc_high - check.mc_low > 0.04
    assert check.verdict(0.02) == UNDECIDED
    n = check.replicas_to_decide(0.02)
    # the RMS interval's width ~ t s / (sqrt(n) sqrt(M)) = 0.04 at the decision
    s, m = float(np.std(rms**2, ddof=1)), float(np.mean(rms**2))
    assert n == pytest.approx((1.96 * s / (0.04 * np.sqrt(m))) ** 2, rel=0.05)
    more = report_check(np.sqrt(rng.chisquare(20, n) / 20), prediction=1.0)
    assert more.mc_high - more.mc_low <= 0.045  # that many replicas do narrow it (to sampling of the spread)
    # a wide interval that excludes the prediction, beyond the tolerance, is a decided NO
    assert report_check(rms * 1.3, prediction=1.0).verdict(0.02) == DISAGREES
    # one hand-edited replica: the interval swallows the prediction, and only an absurd count would decide it
    edited = rms.copy()
    edited[0] = 20.0
    wild = report_check(edited, prediction=1.0)
    assert wild.verdict(0.02) == UNDECIDED and wild.replicas_to_decide(0.02) > 10**5


def report_check(rms: np.ndarray, prediction: float) -> ScoreCheck:
    """The check `montecarlo.report` makes of these per-replica RMS scores."""
    plan = SimpleNamespace(prediction=Prediction("model", {"e": prediction**2}, None, None),
                           pilot_name="p", task=SimpleNamespace(run_in_s=0.0, disturbance=SimpleNamespace(kind="k")),
                           window_s=1.0)
    return report(plan, {"e": rms}, 0.0, 1).checks[0]
