"""The root locus of one gain (`linear.gain_ranges`) against the eigenvalues, gain by gain."""

import dataclasses

import numpy as np
import pytest

from simpilot.errors import NumericalError
from simpilot.linear.discrete import DiscreteSystem, feedback, growth_rate
from simpilot.linear.gain_ranges import GainStability, rank_one
from simpilot.linear.statespace import realise, zoh
from simpilot.pilots.structural.model import StructuralModel, frozen_system
from simpilot.pilots.structural.reading import read_cases
from simpilot.pilots.structural.rule import axis_plant, element_plant
from simpilot.task import load_task

from .conftest import HESS, SMALL

DT = 0.01
BOUNDS = (1e-4, 1e3)


def _loops():
    """(label, M0, dM) of the Table's pilots, both switch positions and signs, on their own elements and on the
    K/s laboratory task's plant (a first-order lag behind the integrator), each also behind a 0.3 s transport
    delay (30 ticks of shift register)."""
    cases, _ = read_cases(HESS)
    lab = axis_plant(load_task(SMALL).plant, "error_deg", "u", DT).discrete
    for case in cases:
        for plant_name, plant in (("own element", element_plant(case.element, DT).discrete), ("lab plant", lab)):
            for position, sign, delay_ticks in [(p, s, d) for p in (0, 1) for s in (1, -1) for d in (0, 30)]:
                params = dataclasses.replace(case.params, K_e=float(sign), K_edot=float(sign))
                unit = frozen_system(StructuralModel(params), position, DT)
                looped = DiscreteSystem.delay(delay_ticks).then(plant) if delay_ticks else plant
                M0 = feedback(looped, DiscreteSystem(unit.Phi, unit.G, 0 * unit.C, unit.D)).Phi
                yield (f"{case.name} on {plant_name}, switch {position}, sign {sign:+d}, delay {delay_ticks}", M0,
                       feedback(looped, unit).Phi - M0)
    # conditionally stable: (s + 1)^2 / s^3 is stable in a band of gains; with a lightly damped resonance over
    # a better damped antiresonance at 20 rad/s, in two bands; the pilot a one-tick delay
    resonance = (np.polymul([1, 2, 1], [1, 20.0, 400.0]), np.polymul([1, 0, 0, 0], [1, 0.4, 400.0]))
    for name, (num, den) in (("(s+1)^2/s^3", ([1, 2, 1], [1, 0, 0, 0])), ("(s+1)^2/s^3 with a resonance", resonance)):
        A, B, C, D = realise(np.array(num, float), np.array(den, float))
        held = zoh(A, B, DT)
        plant, unit = DiscreteSystem(held.Phi, held.G_late, -C, -D), DiscreteSystem.delay(1)
        M0 = feedback(plant, DiscreteSystem(unit.Phi, unit.G, 0 * unit.C, unit.D)).Phi
        yield name, M0, feedback(plant, unit).Phi - M0


@pytest.fixture(scope="module")
def loops():
    return list(_loops())


@pytest.mark.parametrize("slowest_rad_s", [0.01, 0.0])
def test_locus_stability_is_the_eigenvalues_at_every_gain(loops, slowest_rad_s):
    """At 36 gains over the bounds, on the loops (up to 74 states), the locus's flag is growth_rate < 0 (gains
    within 1e-7 of a boundary gain left out); the loops include ones with none, one and two stable ranges.
    Without a slowest mode, the loops with a pole held on the unit circle are left out: it is neither stable
    nor unstable, and rounding decides."""
    gains = np.logspace(-4, 3, 36)
    shapes = set()
    for label, M0, dM in loops:
        if slowest_rad_s == 0 and np.any(np.abs(np.abs(np.linalg.eigvals(M0 + dM)) - 1) < 1e-6):
            continue
        locus = GainStability(M0, dM, DT, slowest_rad_s, BOUNDS)
        clear = np.all(np.abs(gains[:, None] / locus.edges[None, :] - 1) > 1e-7, axis=1)
        eig = growth_rate(M0 + gains[clear, None, None] * dM, DT, slowest_rad_s) < 0
        flags = locus(gains[clear])
        assert np.array_equal(flags, eig), (label, gains[clear][flags != eig])
        shapes.add(int(np.sum(np.diff(np.concatenate([[0], flags.astype(int)])) == 1)))
    assert {0, 1, 2} <= shapes


def test_boundary_gains_are_where_the_poles_cross(loops):
    """Just below and above each boundary gain the eigenvalues' growth rate changes sign (or a pole enters as
    another leaves); the gains are solved to far better than the bisection's 0.1 %."""
    crossed = 0
    for label, M0, dM in loops[:16] + loops[-2:]:
        locus = GainStability(M0, dM, DT, 0.01, BOUNDS)
        for K, before, after in zip(locus.edges, locus.stable[:-1], locus.stable[1:]):
            if before != after:
                below, above = growth_rate(M0 + K * np.array([1 - 1e-7, 1 + 1e-7])[:, None, None] * dM, DT, 0.01)
                assert (below < 0) == before and (above < 0) == after, (label, K)
                crossed += 1
    assert crossed >= 10


def test_a_gain_of_higher_rank_is_refused():
    with pytest.raises(NumericalError, match="rank above one"):
        rank_one(np.eye(3))
    with pytest.raises(NumericalError, match="does not enter"):
        rank_one(np.zeros((3, 3)))
