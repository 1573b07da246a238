"""Structural-model parameters for an arbitrary single-axis plant (seed 003's rules, made automatic).

The seed fits K_e, K_2, P_1 and T_1 to data and fixes the rest; k "is determined once Y_c is
specified" (Y_c ~ K/s^k near crossover) and K_edot is "as large as possible under the single
constraint of guaranteeing only absolute stability in the rate tracking loop". For a plant the seed
never saw, simpilot takes the Table 1 row of order k and keeps each gain's relation to the
stability limit that row has on its own element:

1. Y_c = -de/du (Hess's sign: e = r - Y_c u, r the disturbance); stability is tested on the exact
   discrete loop the realisation runs (`model.frozen_system`, vehicle ZOH), modes slower than
   `slowest_mode_rad_s` left out (they do not matter over a run; the flown loop is checked whole).
2. For each row (order k), sign and T_1 on a ladder T_1,row 2^j (j = 0, +1, -1, ..., T_1 is "to some
   extent" free): the stable ranges of the switch-0 gain (K_e) and switch-1 gain (K_edot);
   K_e = max(K_hi / GM_row, sqrt(K_lo K_hi)), GM_row = K_hi / K_e of the row on its own element (so a
   pure K/s^k plant gets the Table K_e back); K_edot = rate_gain_fraction x its critical gain.
   Every gain must keep at least the smallest gain margin the Table rows have on their own elements,
   on each side of its stable range.
3. The averaged open loop Y_p Y_c (Eqs 6-7) must cross over at w_c >= min_crossover_rad_s where the
   plant's log-slope lies between k - 1 and k + 1 (k is one of the two orders bracketing it; clipped to
   the rows' orders): "Y_c ~ K/s^k in the region of crossover". Among such designs the one with the
   smallest |j| wins, then the sign that matches Re[Y_c(j w_c) (j w_c)^k], then the highest
   crossover (the pilot takes the widest-band strategy that stays stable).
4. The remnant's K is the equivalent gain K_p = |Y_c(j w_c)| w_c^k.
5. (`DesignRule.sight`) The gains' stable ranges hold on the displaced-sight family too: rolling a sight by
   delta about its boresight moves a target at (azimuth a, elevation e) to (a - e delta, e + a delta), so a
   target displaced by e_0 in elevation adds -e_0 delta to the azimuth display's response to the stick (and
   a_0 delta to the elevation's). Linearised about the centred sight this term vanishes; it is the other
   axis's error that sets it, and at e_0 of a few degrees it changes the azimuth loop's gain near crossover
   by a factor of order one (the A-4's bank response: issue 26). Step 2's ranges are intersected over the
   nominal plant and its displacements +-displacement_deg (delta taken as the roll signal's perturbation).
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ...analysis import loop_margins
from ...closed_loop import element_response
from ...errors import ConfigError, NumericalError
from ...linear.gain_ranges import GainStability
from ...linear.discrete import DiscreteSystem, feedback
from ...linear.statespace import realise, zoh
from ...plant import DesignPlant
from .model import ControlledElement, HessCase, StructuralModel, StructuralParameters, frozen_system


@dataclass(frozen=True)
class SightRotation:
    """The sight whose roll couples its axes (rule step 5): its azimuth and elevation displays, the roll
    (bank) signal, and the displacement of the target the gains must tolerate on the other axis."""

    azimuth: str
    elevation: str
    roll: str
    displacement_deg: float


@dataclass(frozen=True)
class DesignRule:
    rate_gain_fraction: float = 0.95
    slowest_mode_rad_s: float = 0.01
    min_crossover_rad_s: float = 0.5
    min_gain_margin_db: float = 0.0    # a stated floor on K_e's gain margins, both sides of its stable range
    min_phase_margin_deg: float = 0.0  # a stated floor on the averaged loop's phase margin
    T1_ladder: tuple[int, ...] = (0, 1, -1, 2, -2, 3, -3, 4, -4, 5, -5, 6, -6)
    gain_grid: tuple[float, float, int] = (1e-4, 1e3, 71)  # log-spaced scan before bisection
    sight: SightRotation | None = None  # step 5: the displaced-sight family the gains must also hold


@dataclass(frozen=True)
class AxisPlant:
    """One display / control pair: the exact discrete map u -> display and Y_c(j w) = -display/u."""

    name: str
    discrete: DiscreteSystem
    Y_c: Callable[[np.ndarray], np.ndarray]


def element_plant(element: ControlledElement, dt: float) -> AxisPlant:
    """A controlled element as a plant: display = -Y_c u (Hess's e = d - m)."""
    A, B, C, D = realise(element.gain * element.num, element.den)
    disc = zoh(A, B, dt)
    return AxisPlant(element.name, DiscreteSystem(disc.Phi, disc.G_late, -C, -D), lambda w: element(1j * w))


@dataclass(frozen=True)
class AxisDesign:
    plant: str
    row: str
    params: StructuralParameters
    equivalent_gain: float
    sign: int
    crossover_rad_s: float
    phase_margin_deg: float
    slope: float
    K_e_range: tuple[float, float]
    K_edot_range: tuple[float, float]
    displaced: tuple[str, ...] = ()  # the family's other plants, on which the ranges hold too (step 5)

    def element(self) -> ControlledElement:
        """K_p / s^k: the equivalent element whose gain scales the remnant."""
        k = self.params.k
        return ControlledElement(f"{self.plant} ~ K/s^{k}", self.equivalent_gain, np.array([1.0]),
                                 np.concatenate([[1.0], np.zeros(k)]))


def _unit(params: StructuralParameters, position: int, dt: float, sign: int) -> DiscreteSystem:
    """The frozen pilot with unit gain (times sign) on the switched path."""
    return frozen_system(StructuralModel(dataclasses.replace(params, K_e=float(sign), K_edot=float(sign))), position, dt)


def stable_gain_ranges(plant: AxisPlant, unit: DiscreteSystem, dt: float, rule: DesignRule) -> list[tuple[float, float]]:
    """Ranges of the gain K > 0 on `unit`'s output for which the loop is stable: a log-spaced scan of
    `rule.gain_grid`, edges bisected to 0.1 % (a range touching the scan's ends extends to 0 or infinity). The
    stability at each gain is read off the gain's root locus (`linear.gain_ranges.GainStability`)."""
    if np.any(unit.D):
        raise ValueError("stable_gain_ranges needs a strictly proper pilot")
    # with D_c = 0 the loop matrix is affine in the gain: M(K) = M0 + K (M1 - M0), M1 - M0 of rank one
    M0 = feedback(plant.discrete, DiscreteSystem(unit.Phi, unit.G, 0 * unit.C, unit.D)).Phi
    dM = feedback(plant.discrete, unit).Phi - M0
    lo, hi, n = rule.gain_grid
    grid = np.logspace(np.log10(lo), np.log10(hi), n)
    stable = GainStability(M0, dM, dt, rule.slowest_mode_rad_s, (lo, hi))

    def edge(a: float, b: float) -> float:  # stable(a) != stable(b)
        sa = stable(a)[0]
        while b / a > 1.001:
            m = np.sqrt(a * b)
            if stable(m)[0] == sa:
                a = m
            else:
                b = m
        return np.sqrt(a * b)

    flags = stable(grid)
    ranges = []
    i = 0
    while i < n:
        if not flags[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and flags[j + 1]:
            j += 1
        start = 0.0 if i == 0 else edge(grid[i - 1], grid[i])
        end = np.inf if j == n - 1 else edge(grid[j], grid[j + 1])
        ranges.append((start, end))
        i = j + 1
    return ranges


def intersection(range_sets: list[list[tuple[float, float]]]) -> list[tuple[float, float]]:
    """The gains in a range of every set (each set a union of disjoint ranges)."""
    common = [(0.0, np.inf)]
    for ranges in range_sets:
        common = [(max(a, c), min(b, d)) for a, b in common for c, d in ranges if max(a, c) < min(b, d)]
    return sorted(common)


def family_gain_ranges(plants: tuple[AxisPlant, ...], unit: DiscreteSystem, dt: float,
                       rule: DesignRule) -> list[tuple[float, float]]:
    """The gains for which the loop is stable on every plant of the family (the members after one that leaves
    none are not scanned)."""
    common = [(0.0, np.inf)]
    for p in plants:
        common = intersection([common, stable_gain_ranges(p, unit, dt, rule)])
        if not common:
            break
    return common


def row_gain_margin(row: HessCase, dt: float, rule: DesignRule) -> float:
    """K_hi / K_e of a Table row on its own element (upper limit of the stable range holding K_e)."""
    ranges = stable_gain_ranges(element_plant(row.element, dt), _unit(row.params, 0, dt, 1), dt, rule)
    for lo, hi in ranges:
        if lo <= row.params.K_e <= hi and np.isfinite(hi):
            return hi / row.params.K_e
    raise NumericalError(f"Table row {row.name}: its own switch-0 loop is not stable with finite gain margin")


def design_axis(plant: AxisPlant, rows: dict[int, HessCase], dt: float, rule: DesignRule = DesignRule(),
                displaced: tuple[AxisPlant, ...] = ()) -> AxisDesign:
    """The structural pilot for `plant` by the rule in this module's docstring, its gains also stable on the
    `displaced` plants (step 5; `displaced_plants`)."""
    family = (plant,) + tuple(displaced)
    w = np.logspace(-2, 2, 2000)
    Yc = plant.Y_c(w)
    slope = -np.gradient(np.log(np.abs(Yc)), np.log(w))
    orders = sorted(rows)
    margins = {k: row_gain_margin(rows[k], dt, rule) for k in orders}
    least = min(margins.values()) * (1 - 1e-9)
    stated = 10 ** (rule.min_gain_margin_db / 20) * (1 - 1e-9)
    tried = []
    for j in rule.T1_ladder:
        found = []
        for k, sign in itertools.product(orders, (1, -1)):
            row = rows[k]
            params = dataclasses.replace(row.params, T1_s=row.params.T1_s * 2.0**j)
            label = f"k={k} sign={sign:+d} T1={params.T1_s:.3g} s"
            r0 = [r for r in family_gain_ranges(family, _unit(params, 0, dt, sign), dt, rule) if np.isfinite(r[1])]
            r1 = family_gain_ranges(family, _unit(params, 1, dt, sign), dt, rule) if r0 else []
            if not r1:
                tried.append(f"{label}: a switch position has no stable gain")
                continue
            (lo, hi), (lo1, hi1) = r0[-1], r1[-1]
            K_e = max(hi / margins[k], np.sqrt(lo * hi)) if lo > 0 else hi / margins[k]
            K_edot = rule.rate_gain_fraction * hi1 if np.isfinite(hi1) else row.params.K_edot
            if min(hi / K_e, K_e / lo if lo else np.inf, K_edot / lo1 if lo1 else np.inf) < least:
                tried.append(f"{label}: gain margin below the Table rows' {least:.3g}")
                continue
            if min(hi / K_e, K_e / lo if lo else np.inf) < stated:
                tried.append(f"{label}: K_e's gain margin {min(hi / K_e, K_e / lo if lo else np.inf):.3g} below the "
                             f"stated {stated:.3g}")
                continue
            p = dataclasses.replace(params, K_e=sign * K_e, K_edot=sign * K_edot)
            mg = loop_margins(w, StructuralModel(p).averaged(w) * Yc, crossing="last")
            wc = mg.crossover_rad_s
            if not (np.isfinite(wc) and wc >= rule.min_crossover_rad_s):
                tried.append(f"{label}: crossover {wc:.3g} rad/s")
                continue
            if not mg.phase_margin_deg >= rule.min_phase_margin_deg:
                tried.append(f"{label}: phase margin {mg.phase_margin_deg:.3g} deg")
                continue
            sl = float(np.interp(np.log(wc), np.log(w), slope))
            bracket = {int(np.clip(np.floor(sl), orders[0], orders[-1])), int(np.clip(np.ceil(sl), orders[0], orders[-1]))}
            if k not in bracket:
                tried.append(f"{label}: plant slope {sl:.2f} at crossover {wc:.3g} rad/s")
                continue
            y = np.interp(np.log(wc), np.log(w), Yc.real) + 1j * np.interp(np.log(wc), np.log(w), Yc.imag)
            matches = np.sign((y * (1j * wc) ** k).real) == sign
            found.append(((not matches, -wc), AxisDesign(
                plant.name, row.name, p, float(abs(y) * wc**k), sign, float(wc), mg.phase_margin_deg, sl,
                (float(lo), float(hi)), (float(lo1), float(hi1)), tuple(d.name for d in displaced))))
        if found:
            return min(found, key=lambda f: f[0])[1]
    raise NumericalError(f"{plant.name}: no structural-model design satisfies the rule ({'; '.join(tried[:8])})")


def axis_plant(plant: DesignPlant, display: str, control: str, dt: float) -> AxisPlant:
    """One display / control pair of the design plant (disturbance left out, other controls at zero)."""
    de = element_response(plant, display, control)
    return AxisPlant(f"{display}/{control}", plant.control_to([display], [control], dt), lambda w: -de(w))


def displaced_plants(plant: DesignPlant, nominal: AxisPlant, display: str, control: str, dt: float,
                     sight: SightRotation | None) -> tuple[AxisPlant, ...]:
    """Step 5's family for one axis (`nominal` its `axis_plant`): the display's map with the target displaced by
    +-displacement_deg on the other sight axis, display' = display -+ e_0 roll (azimuth) or display +- a_0 roll
    (elevation), e_0 and a_0 in rad; empty for an axis that is not one of the sight's or without a sight."""
    if sight is None or display not in (sight.azimuth, sight.elevation):
        return ()
    known = plant.discrete(dt).names
    if sight.roll not in known:
        raise ConfigError(f"the structural pilot's sight: roll signal {sight.roll!r} is not a linear signal of the "
                          f"design plant; it has: {', '.join(known)}")
    roll = plant.control_to([sight.roll], [control], dt).C
    sign = -1.0 if display == sight.azimuth else 1.0
    base = nominal.discrete
    return tuple(AxisPlant(f"{d * sight.displacement_deg:+g} deg",
                           DiscreteSystem(base.Phi, base.G, base.C + sign * d * np.deg2rad(sight.displacement_deg) * roll,
                                          base.D), nominal.Y_c)
                 for d in (+1.0, -1.0))
