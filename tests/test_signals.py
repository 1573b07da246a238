"""The signal map: derived signals (linear and root sum of squares), their per-tick evaluation, and
the carrying of mean squares."""

import numpy as np
import pytest

from simpilot.errors import ConfigError
from simpilot.signals import Derived, Signal, SignalMap

V = tuple(Signal(n, "deg") for n in ("a", "b", "c"))
D = (Signal("r", "deg"),)
U = tuple(Signal(n, "in") for n in ("u1", "u2"))
DERIVED = (
    Derived(Signal("e", "deg"), (("r", 1.0), ("a", -1.0))),
    Derived(Signal("f", "deg"), (("e", 2.5), ("c", -0.5), ("u2", 1.0))),
    Derived(Signal("m", "deg"), (("e", 1.0), ("b", 1.0), ("c", 1.0)), root_sum_square=True),
)


@pytest.fixture
def signals():
    return SignalMap(V, D, U, DERIVED)


def test_names_units_and_linear_expansion(signals):
    assert signals.names == ("a", "b", "c", "r", "u1", "u2", "e", "f", "m")
    assert signals.units["u2"] == "in"
    assert signals.linear_terms("f") == {"r": 2.5, "a": -2.5, "c": -0.5, "u2": 1.0}
    assert signals.is_linear("f") and not signals.is_linear("m")
    with pytest.raises(ConfigError, match="signal 'm' is not a linear combination of the blocks' signals"):
        signals.linear_terms("m")
    assert signals.mean_squares({"e": 1.0, "b": 2.0, "c": 4.0}) == {"e": 1.0, "b": 2.0, "c": 4.0, "m": 7.0}


def test_bad_maps_are_refused():
    with pytest.raises(ConfigError, match="derived signal 'e' has the name of another signal"):
        SignalMap(V, D, U, (Derived(Signal("e", "1"), (("a", 1.0),)), Derived(Signal("e", "1"), (("b", 1.0),))))
    with pytest.raises(ConfigError, match=r"derived signal 'x': unknown signal 'y' \(a term must be declared before it\)"):
        SignalMap(V, D, U, (Derived(Signal("x", "1"), (("y", 1.0),)), Derived(Signal("y", "1"), (("a", 1.0),))))
    with pytest.raises(ConfigError, match="control signal 'a' has the name of another signal"):
        SignalMap(V, D, (Signal("a", "in"),))
    with pytest.raises(ConfigError, match="unknown display 'z'; known: a, b, c"):
        SignalMap(V, D, U).check(["a", "z"], "display")
    with pytest.raises(ConfigError, match="display 'a' listed more than once"):
        SignalMap(V, D, U).check(["a", "b", "a"], "display")


def test_plan_evaluates_what_it_is_asked_in_order(signals):
    rng = np.random.default_rng(0)
    vehicle, dist, controls = rng.standard_normal((5, 3)), rng.standard_normal((5, 1)), rng.standard_normal((5, 2))
    a, b, c = vehicle.T
    (r,), (_, u2) = dist.T, controls.T
    e = r - a
    expected = {"m": np.sqrt(e * e + b * b + c * c), "u2": u2, "f": 2.5 * e - 0.5 * c + u2, "b": b, "a": a}
    plan = signals.plan(list(expected))
    assert plan.vehicle_outputs == ("a", "b", "c") and plan.disturbance_outputs == ("r",)  # order of first use
    # the blocks deliver more columns than the plan reads, in their own order
    plan.bind(("b", "c", "a"), ("r",))
    got = plan.evaluate(vehicle[:, [1, 2, 0]], dist, controls)
    assert got.shape == (5, 5)
    for j, values in enumerate(expected.values()):
        np.testing.assert_allclose(got[:, j], values, rtol=1e-15)
    np.testing.assert_array_equal(got[:, 1], u2)  # copies are exact


def test_plan_of_nothing(signals):
    plan = signals.plan([])
    plan.bind((), ())
    assert plan.evaluate(np.zeros((4, 0)), np.zeros((4, 0)), np.zeros((4, 2))).shape == (4, 0)
