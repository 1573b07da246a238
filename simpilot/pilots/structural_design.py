"""Structural-model parameters for an arbitrary single-axis plant (seed 003's rules, made automatic).

The seed fits K_e, K_2, P_1 and T_1 to data and fixes the rest; k "is determined once Y_c is
specified" (Y_c ~ K/s^k near crossover) and K_edot is "as large as possible under the single
constraint of guaranteeing only absolute stability in the rate tracking loop". For a plant the seed
never saw, simpilot takes the Table 1 row of order k and keeps each gain's relation to the
stability limit that row has on its own element:

1. Y_c = -d e / d u (Hess's sign: e = d - Y_c u); stability is tested on the exact discrete loop the
   realisation runs (`StructuralPilot.discrete_system`, vehicle ZOH), modes slower than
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
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy import signal

from ..analysis import loop_margins
from ..config import check_number
from ..errors import ConfigError
from ..statespace import DiscreteSystem, feedback_matrix, growth_rate, loop_growth_rate, zoh
from ..task import pilot_axes
from .structural import StructuralAxesPilot, StructuralPilot
from .structural_model import ControlledElement, HessCase, StructuralModel, StructuralParameters, read_cases


@dataclass(frozen=True)
class DesignRule:
    rate_gain_fraction: float = 0.95
    slowest_mode_rad_s: float = 0.01
    min_crossover_rad_s: float = 0.5
    T1_ladder: tuple[int, ...] = (0, 1, -1, 2, -2, 3, -3, 4, -4, 5, -5, 6, -6)
    gain_grid: tuple[float, float, int] = (1e-4, 1e3, 71)  # log-spaced scan before bisection


@dataclass(frozen=True)
class AxisPlant:
    """One display / control pair: the exact discrete map u -> display and Y_c(j w) = -display/u."""

    name: str
    discrete: DiscreteSystem
    Y_c: Callable[[np.ndarray], np.ndarray]


def element_plant(element: ControlledElement, dt: float) -> AxisPlant:
    """A controlled element as a plant: display = -Y_c u (Hess's e = d - m)."""
    A, B, C, D = signal.tf2ss(element.gain * element.num, element.den)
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

    def element(self) -> ControlledElement:
        """K_p / s^k: the equivalent element whose gain scales the remnant."""
        k = self.params.k
        return ControlledElement(f"{self.plant} ~ K/s^{k}", self.equivalent_gain, np.array([1.0]),
                                 np.concatenate([[1.0], np.zeros(k)]))


def _unit(params: StructuralParameters, position: int, dt: float, sign: int) -> DiscreteSystem:
    """The frozen pilot with unit gain (times sign) on the switched path."""
    p = dataclasses.replace(params, K_e=float(sign), K_edot=float(sign))
    dummy = ControlledElement("", 1.0, np.array([1.0]), np.array([1.0]))
    return StructuralPilot(StructuralModel(p), dummy, dt, "e", "u", remnant=False).discrete_system(position)


def stable_gain_ranges(plant: AxisPlant, unit: DiscreteSystem, dt: float, rule: DesignRule) -> list[tuple[float, float]]:
    """Ranges of the gain K > 0 on `unit`'s output for which the loop is stable (edges bisected to
    0.1 %; a range touching the scan's ends extends to 0 or infinity)."""
    if np.any(unit.D):
        raise ConfigError("stable_gain_ranges needs a strictly proper pilot")
    # with D_c = 0 the loop matrix is affine in the gain: M(K) = M0 + K (M1 - M0)
    M0 = feedback_matrix(plant.discrete, DiscreteSystem(unit.Phi, unit.G, 0 * unit.C, unit.D))
    dM = feedback_matrix(plant.discrete, unit) - M0
    lo, hi, n = rule.gain_grid
    grid = np.logspace(np.log10(lo), np.log10(hi), n)

    def stable(K: np.ndarray) -> np.ndarray:
        K = np.atleast_1d(K)
        return growth_rate(M0 + K[:, None, None] * dM, dt, rule.slowest_mode_rad_s) < 0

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


def row_gain_margin(row: HessCase, dt: float, rule: DesignRule) -> float:
    """K_hi / K_e of a Table row on its own element (upper limit of the stable range holding K_e)."""
    ranges = stable_gain_ranges(element_plant(row.element, dt), _unit(row.params, 0, dt, 1), dt, rule)
    for lo, hi in ranges:
        if lo <= row.params.K_e <= hi and np.isfinite(hi):
            return hi / row.params.K_e
    raise ConfigError(f"Table row {row.name}: its own switch-0 loop is not stable with finite gain margin")


def design_axis(plant: AxisPlant, rows: dict[int, HessCase], dt: float, rule: DesignRule = DesignRule()) -> AxisDesign:
    """The structural pilot for `plant` by the rule in this module's docstring."""
    w = np.logspace(-2, 2, 2000)
    Yc = plant.Y_c(w)
    slope = -np.gradient(np.log(np.abs(Yc)), np.log(w))
    orders = sorted(rows)
    margins = {k: row_gain_margin(rows[k], dt, rule) for k in orders}
    least = min(margins.values()) * (1 - 1e-9)
    tried = []
    for j in rule.T1_ladder:
        found = []
        for k, sign in itertools.product(orders, (1, -1)):
            row = rows[k]
            params = dataclasses.replace(row.params, T1_s=row.params.T1_s * 2.0**j)
            label = f"k={k} sign={sign:+d} T1={params.T1_s:.3g} s"
            r0 = [r for r in stable_gain_ranges(plant, _unit(params, 0, dt, sign), dt, rule) if np.isfinite(r[1])]
            r1 = stable_gain_ranges(plant, _unit(params, 1, dt, sign), dt, rule) if r0 else []
            if not r1:
                tried.append(f"{label}: a switch position has no stable gain")
                continue
            (lo, hi), (lo1, hi1) = r0[-1], r1[-1]
            K_e = max(hi / margins[k], np.sqrt(lo * hi)) if lo > 0 else hi / margins[k]
            K_edot = rule.rate_gain_fraction * hi1 if np.isfinite(hi1) else row.params.K_edot
            if min(hi / K_e, K_e / lo if lo else np.inf, K_edot / lo1 if lo1 else np.inf) < least:
                tried.append(f"{label}: gain margin below the Table rows' {least:.3g}")
                continue
            p = dataclasses.replace(params, K_e=sign * K_e, K_edot=sign * K_edot)
            mg = loop_margins(w, StructuralModel(p).averaged(w) * Yc, crossing="last")
            wc = mg.crossover_rad_s
            if not (np.isfinite(wc) and wc >= rule.min_crossover_rad_s):
                tried.append(f"{label}: crossover {wc:.3g} rad/s")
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
                (float(lo), float(hi)), (float(lo1), float(hi1)))))
        if found:
            return min(found, key=lambda f: f[0])[1]
    raise ConfigError(f"{plant.name}: no structural-model design satisfies the rule ({'; '.join(tried[:8])})")


def vehicle_plant(task, displays, controls) -> DiscreteSystem:
    """`controls` -> `displays` of a task's linear vehicle (other controls held at zero), exact ZOH,
    the disturbance states left out."""
    m, iv = task.aircraft.model, task.vehicle_index
    rows, cols = m.output_index(list(displays)), m.input_index(list(controls))
    if np.any(m.D[np.ix_(rows, cols)]):
        raise ConfigError("structural pilot: a display has feedthrough from a control")
    disc = zoh(m.A[np.ix_(iv, iv)], m.B[iv][:, cols], task.dt_s)
    return DiscreteSystem(disc.Phi, disc.G_late, m.C[np.ix_(rows, iv)], np.zeros((len(rows), len(cols))))


def vehicle_axis_plant(task, display: str, control: str) -> AxisPlant:
    """One display / control pair of a task's linear vehicle as a plant."""
    return AxisPlant(f"{display}/{control}", vehicle_plant(task, [display], [control]),
                     lambda w: -task.aircraft.model.frequency_response(w, display, control))


def read_rule(sec) -> DesignRule:
    return DesignRule(
        rate_gain_fraction=sec.number("rate_gain_fraction", DesignRule.rate_gain_fraction, positive=True),
        slowest_mode_rad_s=sec.number("slowest_mode_rad_s", DesignRule.slowest_mode_rad_s, nonnegative=True),
        min_crossover_rad_s=sec.number("min_crossover_rad_s", DesignRule.min_crossover_rad_s, nonnegative=True),
    )


def read_rows(sec) -> dict[int, HessCase]:
    """The Table rows named in `rows`, keyed by their order k, from the structural-model data file."""
    cases, _ = read_cases(sec.path("table"))
    by_name = {c.name: c for c in cases}
    rows: dict[int, HessCase] = {}
    for name in sec.strings("rows"):
        if name not in by_name:
            raise ConfigError(f"{sec.where}: row {name!r} is not in {sec.string('table')}; known: {', '.join(by_name)}")
        row = by_name[name]
        if row.params.k in rows:
            raise ConfigError(f"{sec.where}: rows {rows[row.params.k].name!r} and {name!r} have the same order k")
        rows[row.params.k] = row
    if not rows:
        raise ConfigError(f"{sec.where}: 'rows' is empty")
    return rows


def structural_pilot(task) -> StructuralAxesPilot:
    """`[pilots.structural]` of a task: each axis designed by the rule; each remnant scaled by the
    running error variance from its averaged-loop closure value, or held at the remnant-free variance
    where there is no closure; the two-axis loop checked in every combination of switch positions."""
    sec = task.pilots.section("structural")
    rule, rows = read_rule(sec), read_rows(sec)
    dwell = sec.data.get("dwell_1_s", [0.5, 5.0])
    if not (isinstance(dwell, list) and len(dwell) == 2):
        raise ConfigError(f"{sec.where}: 'dwell_1_s' must be [min, max] seconds")
    switching = dict(dwell_1_s=tuple(check_number(v, f"{sec.where}: dwell_1_s") for v in dwell),
                     dwell_0_min_s=sec.number("dwell_0_min_s", 0.5, positive=True))
    time_constant = sec.number("remnant_variance_time_constant_s", 10.0, positive=True)
    designs = [(display, control, design_axis(vehicle_axis_plant(task, display, control), rows, task.dt_s, rule))
               for _, display, control in pilot_axes(task, "structural")]

    def axes(variances=None, running=None):
        return [StructuralPilot(StructuralModel(d.params), d.element(), task.dt_s, display, control, **switching,
                                variance_time_constant_s=time_constant if running is None or running[i] else np.inf,
                                initial_error_variance=1.0 if variances is None else float(variances[i]))
                for i, (display, control, d) in enumerate(designs)]

    prediction = averaged_prediction(task, axes())
    pilot = StructuralAxesPilot(axes(prediction.error_variance, prediction.running), task.displays, task.controls)
    pilot.designs, pilot.prediction = [d for _, _, d in designs], prediction
    plant = vehicle_plant(task, pilot.displays, task.controls)
    pilot.growth_rates = {}
    dwell_max = switching["dwell_1_s"][1]
    for positions in itertools.product((0, 1), repeat=len(designs)):
        rate = loop_growth_rate(plant, pilot.discrete_system(positions), task.dt_s, rule.slowest_mode_rad_s)
        pilot.growth_rates[positions] = rate
        # error tracking (all switches at 0, where they spend most time) must be stable; a combination
        # with switches at 1 lasts at most one dwell and may not double a mode within it
        limit = 0.0 if not any(positions) else np.log(2) / dwell_max
        if rate >= limit:
            raise ConfigError(f"{sec.where}: the designed loop with switch positions {positions} grows at "
                              f"{rate:.3g} 1/s (limit {limit:.3g})")
    return pilot


@dataclass(frozen=True)
class AveragedPrediction:
    """Stationary statistics of the task's loop with every switch averaged (Eqs 6-7) and the
    output-injected remnant of each axis scaled by its error variance, sigma^2 = A + B sigma^2.
    An axis with B_ii >= 1 has no such closure (its remnant alone would carry more than its error
    variance): its remnant is scaled by the remnant-free A_i instead (`running` False); the others
    close among themselves."""

    variance: dict[str, float]  # every output and control, remnant included
    A: np.ndarray               # remnant-free error variances of the axes
    B: np.ndarray               # error variance of axis i per unit error variance scaling axis j's remnant
    running: np.ndarray         # bool per axis: remnant follows the running error variance

    @property
    def error_variance(self) -> np.ndarray:
        """The sigma_ed^2 that scales each axis's remnant."""
        f, x = self.running, self.A.copy()
        if f.any():
            rhs = self.A[f] + self.B[np.ix_(f, ~f)] @ self.A[~f]
            x[f] = np.linalg.solve(np.eye(int(f.sum())) - self.B[np.ix_(f, f)], rhs)
        return x


def _running_axes(B: np.ndarray) -> np.ndarray:
    f = np.diag(B) < 1
    if f.any() and np.max(np.abs(np.linalg.eigvals(B[np.ix_(f, f)]))) >= 1:
        f[:] = False
    return f


def averaged_prediction(task, axes: list[StructuralPilot]) -> AveragedPrediction:
    """Frequency-domain statistics of the task's vehicle closed by `axes` with the switch averaged:
    u = Y(jw) e + n, e = P_ed x_d + P_eu u, y = P_yd x_d + P_yu u, with the sines' state amplitudes or
    the shaping filter's noise as x_d; variance (1/pi) int_0^inf of each two-sided spectrum."""
    m, iv, idist = task.aircraft.model, task.vehicle_index, task.disturbance_index
    out_names, in_names = m.output_names, list(task.controls)
    cols = m.input_index(in_names)
    disp = m.output_index([a.displays[0] for a in axes])
    ctrl = [in_names.index(a.control) for a in axes]
    Avv, Avd, Bv = m.A[np.ix_(iv, iv)], m.A[np.ix_(iv, idist)], m.B[iv][:, cols]
    Cv, Cd, D = m.C[:, iv], m.C[:, idist], m.D[:, cols]
    n_u = len(cols)

    def loop(omega: np.ndarray):
        """(T_d, T_n): signals [outputs; controls] per unit x_d and per unit remnant of each axis."""
        s = 1j * omega[:, None, None]
        R = np.linalg.solve(s * np.eye(len(iv)) - Avv, np.concatenate([Bv, Avd], axis=1)[None])
        Pyu, Pyd = Cv @ R[:, :, :n_u] + D, Cv @ R[:, :, n_u:] + Cd
        Y = np.zeros((len(omega), n_u, len(disp)), complex)
        for i, a in enumerate(axes):
            Y[:, ctrl[i], i] = a.model.averaged(omega)
        S = np.linalg.inv(np.eye(n_u) - Y @ Pyu[:, disp])          # u = S (Y P_ed x_d + n)
        Tud, Tun = S @ Y @ Pyd[:, disp], S[:, :, ctrl]
        return (np.concatenate([Pyd + Pyu @ Tud, Tud], axis=1), np.concatenate([Pyu @ Tun, Tun], axis=1))

    names = out_names + in_names
    gains = np.array([a.model.p.display_gain for a in axes])
    w = np.logspace(-4, 4, 40001)  # the remnant falls as w^-2 beyond 1/T_3: 1e4 rad/s bounds the tail
    T_d, T_n = loop(w)
    shape = np.stack([a.model.remnant_shape(w) * a.model.p.rho / (a.element.gain * a.model.p.display_gain) ** 2
                      for a in axes], axis=1)                            # remnant PSD per unit sigma_ed^2
    rem = np.trapezoid(np.abs(T_n) ** 2 * shape[:, None, :] * w[:, None, None], np.log(w), axis=0) / np.pi
    if task.disturbance.kind == "sum_of_sines":
        Td_s, _ = loop(task.sines.omega_rad_s)
        dist = np.sum(np.abs(np.einsum("fsd,fd->fs", Td_s, task.sine_state_amplitudes)) ** 2, axis=0) / 2
    else:
        f = task.shaping_filter
        Hx = np.array([f.state_response(x) for x in w])
        dist = np.trapezoid(np.abs(np.einsum("fsd,fd->fs", T_d, Hx)) ** 2 * f.intensity * w[:, None], np.log(w), axis=0) / np.pi
    A = gains**2 * dist[disp]
    B = gains[:, None] ** 2 * rem[disp]
    pred = AveragedPrediction({}, A, B, _running_axes(B))
    var = dist + rem @ pred.error_variance
    return dataclasses.replace(pred, variance=dict(zip(names, map(float, var))))
