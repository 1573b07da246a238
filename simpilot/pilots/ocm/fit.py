"""The OCM fitted to a run: its free parameters estimated from the run's measurement (`simpilot.measurement`:
scores, describing function at the forcing harmonics, remnant between them) by weighted nonlinear least
squares, with confidence intervals (Wald's and the profile likelihood's) and what the run cannot tell.

Parameters theta, in natural coordinates: observation_noise_ratio_db, motor_noise_ratio_db, delay_s and, where
the task shares visual attention among G > 1 groups of its displays ([pilots.ocm.attention]), attention_GROUP
for the first G - 1: the share of the attention left by the groups before it (with two groups, the first
group's fraction). Each theta is set in the task's [pilots.ocm] and read by its own reading
(`reading.read_parameters`, the task's pilot variant included), and the OCM is solved on the task's design
plant and realised at dt as `block.design` does (`solver.solve`, `block.OcmPilot`), its noise fixed point started
from the nearest solution so far, scaled by the ratios (V_y,i ~ rho_0 / f_i, V_u ~ rho_m: a warm start).

The prediction f(theta) of the measurement is the exact discrete loop the simulation runs, the plant at dt
closed by the OCM realisation's `discrete_system()` (`closed_loop.discrete_loop`: s[k+1] = M s + N n + B_e x_d,
signal = H s + J n + J_e x_d), so that a run flown by the OCM is predicted without model bias (the continuous
OCM differs from it by 1-2 % at dt = 0.01 s):

* Y(w) = u / e of the loop's steady-state responses to a sine of the disturbance filter's state response g(w)
  at w: s = (zI - M)^-1 B_e g, signal = H s + J_e g, z = e^{j w dt}: what U_k / E_k estimates in the closed
  loop, cross-axis coupling included;
* gap PSDs: dt |T(z)|^2 summed over the noises, T = H (zI - M)^-1 N + J the loop's response to the pilot's unit
  observation and motor noises, averaged over each gap's bins, plus `Measurement.gap_log_bias`;
* scores: the loop's stationary mean squares (`DiscreteLoop.mean_squares`, the sines through the same
  Hessenberg solves: `mean_squares`) with the operating point and the root sums of squares (`prediction.complete`).

The realisation's delay is a whole number of ticks: between d = floor(tau / dt) and d + 1 the predictions
(log-magnitudes, phases, logs) are interpolated linearly in tau; they are exact at the ticks.

Fit: residuals r_i = (m_i - f_i(theta)) / se_i (phases wrapped), S = r'r minimised by
`scipy.optimize.least_squares` (ftol 1e-4, xtol 1e-3: on four F-14 runs within 0.002 SE of ftol 1e-6, xtol 1e-4)
within bounds (delay 0.05-0.5 s; ratios -40..0 dB, reaching 10 dB past a task's value outside them; attention
shares 0.02-0.98) from the task's values. Jacobian: forward differences of the solved model (DB_STEP,
ATTENTION_STEP), the delay's the interpolation's exact slope. The residuals are correlated (the scores share
the describing function's and the gaps' bins, u's and e's gaps are coherent), so with J the Jacobian of r,
A = J'J and R_c their correlation (`Measurement.covariance`): C = A^-1 J' R_c J A^-1 (the sandwich;
the Gauss-Newton A^-1 when R_c = I), times chi2 / nu when that exceeds 1, nu = tr((I - J A^-1 J') R_c) being
E[chi2] (n - p for independent residuals); 95 % Wald intervals theta +- t_{0.975, nu} sqrt(C_ii). Under the run's
own spectrum a score's standard error is raised to the fitted OCM's exact window statistics where those are
larger (`OcmRunModel.score_covariance`: a spectrum the window does not resolve), and the fit repeated.

Profile-likelihood intervals: parameter i's holds the values v at which the profile P_i(v), S minimised over the
other free parameters within their bounds, stays under S* + D_i (S* the minimum),

    D_i = t_{0.975, nu}^2 max(1, chi2 / nu) C_ii / (A^-1)_ii,

the threshold that gives the Wald interval back where r is linear in theta: t^2 is chi2_1(0.95) = 3.84 in the
Wald intervals' small-sample form, the scale is theirs, and C_ii / (A^-1)_ii, the sandwich's variance over the
Gauss-Newton one, corrects the rise of r'r for the residuals' correlation (Royall & Tsou 2003's robust adjusted
likelihood). An end where P_i stays under the threshold up to the bound is open. Each endpoint is searched for
(`_Fit._endpoint`) in coordinates y (theta, the attention shares' logits: the profile does not depend on them) by
Venzon & Moolgavkar's (1988) joint iteration on the Gauss-Newton model r(y + d) ~ r + J d: y_i goes to where the
model's profile min over d_o of ||r + J_i d_i + J_o d_o||^2 (the others' least-squares step, within their bounds,
damped by RIDGE: convex in d_i) meets S* + D_i, outwards where the model is under it at y, else back towards the
estimate, and the others take their step. The first step iterates that on a quadratic model of r fitted to the
fit's own solutions (`_Quadratic`), at most TRUST times as far as the linear step; after each evaluation J takes
Broyden's update J += (dr - J d) d' / d'd (d in units of TYPICAL_STEP), an evaluation solving the tick nearest
the delay only (the offset along J's delay column). Once S is within PROFILE_TOL D_i of the threshold and the
others' remaining decrease under that (or y_i stalls: STALL), the evaluations are exact, both ticks and J's
columns by forward differences, and the endpoint is the first point where that holds with them. Full
re-optimisation at the endpoints so found (F-14 run, everything free) puts P_i within -7 % .. +1 % of the
threshold: the endpoints within ~4 % of the half-widths. A parameter the linear model puts under its threshold
at both bounds is tried there first: where S is too, its profile is flat, and it stays at its estimate while the
others are profiled.

Identifiability: a parameter is not identifiable from the run when its profile is flat (its Wald interval is
then unbounded and its correlations undefined), or when its estimate's correlation with another's (C's) passes
CORRELATION_BOUND.

The fit runs BLAS on one thread (its products are small); on the F-14 task an OCM solution and its loop take
~0.1 s, on the laboratory task ~20 ms.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from scipy import optimize
from scipy.special import expit, logit, stdtrit

from ...catalogue import FITTED_PARAMETERS
from ...closed_loop import DiscreteLoop, discrete_loop
from ...resources import one_blas_thread
from ...config import Section
from ...errors import ConfigError, NumericalError
from ...linear.discrete import discrete_lyapunov
from ...measurement import Measurement, layout, wrap
from ...prediction import complete
from ...task import Task
from .block import OcmPilot
from .reading import read_parameters
from .solver import OcmError, OcmParameters, solve

#: forward-difference steps of the Jacobian: large against the noise fixed point's tolerance (1e-6 in log
#: intensity: `solver.FIXED_POINT_TOL`), small against the curvature of the predictions
DB_STEP, ATTENTION_STEP = 0.05, 0.005
#: a parameter's typical change: the fit's variable scales (`least_squares`' x_scale), the warm start's distances
TYPICAL_STEP = {"dB": 10.0, "s": 0.05, "": 0.1}
DELAY_BOUNDS_S = (0.05, 0.5)
RATIO_BOUNDS_DB = (-40.0, 0.0)
ATTENTION_BOUNDS = (0.02, 0.98)
#: a ratio's bounds reach this far past a task value that lies outside RATIO_BOUNDS_DB
RATIO_MARGIN_DB = 10.0
LEVEL = 0.95
#: a profile's endpoint: the objective within PROFILE_TOL of its threshold (as a fraction of it), the others'
#: remaining decrease under that; found in at most PROFILE_STEPS evaluations (module docstring)
PROFILE_TOL, PROFILE_STEPS = 0.05, 20
#: |correlation| of two estimates past which they are reported as confounded
CORRELATION_BOUND = 0.95
#: an attention share's typical change in logits (the profiles' coordinates)
SHARE_STEP = 0.5
#: the profiles' steps: iterations of the first on the quadratic model, the convergence of it and of the linear
#: model's root (in TYPICAL_STEPs), and how many times the linear step's length the first may go
MODEL_STEPS, MODEL_TOL, TRUST = 30, 1e-4, 2.0
#: the damping of the profiles' steps of the other parameters (per TYPICAL_STEP, squared)
RIDGE = 1e-3
#: two steps of x_j shorter together than this fraction of its way from the estimate stall (`_endpoint`)
STALL = 0.02


#: lags of the scores' window statistics computed at once (`OcmRunModel.score_covariance`)
LAG_BLOCK = 64


#: the parameters every fit has (`--fix NAME` holds one); tasks with several attention groups add one
#: ``attention_GROUP`` per group but the last (the shares sum to the task's total)
FITTED = FITTED_PARAMETERS


@dataclass(frozen=True)
class Parameter:
    name: str
    unit: str
    nominal: float  # the task's value
    bounds: tuple[float, float]


class OcmRunModel:
    """The OCM's prediction of a run's measurement for parameters theta (module docstring)."""

    def __init__(self, task: Task, measurement: Measurement):
        if not task.pilots.has("ocm"):
            raise ConfigError(f"{measurement.log_path}: the task ({task.path}) has no [pilots.ocm]: no OCM to fit")
        self.task, self.measurement, self.plant = task, measurement, task.plant
        section = task.pilots.section("ocm")
        self._data, self._where, self._folder = section.data, section.where, section.folder
        self._variant = dict(task.pilot_variants).get("ocm")
        read_parameters(self._section(self._data), task.context, self._variant)  # the task's own values read
        attention = self._data.get("attention", {})
        shown = {d.get("attention_group") for d in self._data.get("displays", []) if d.get("name") in task.displays}
        self._groups = [g for g in attention if g in shown]
        self._attention_total = sum(attention[g] for g in self._groups)
        units, bounds = ("dB", "dB", "s"), (RATIO_BOUNDS_DB, RATIO_BOUNDS_DB, DELAY_BOUNDS_S)
        params = [Parameter(name, unit, self._data[name], bound) for name, unit, bound in zip(FITTED, units, bounds)]
        params = [Parameter(p.name, p.unit, p.nominal, (min(p.bounds[0], p.nominal - RATIO_MARGIN_DB), p.bounds[1]))
                  if p.unit == "dB" else p for p in params]
        left = self._attention_total
        for g in self._groups[:-1]:
            params.append(Parameter(f"attention_{g}", "", attention[g] / left, ATTENTION_BOUNDS))
            left -= attention[g]
        self.parameters = tuple(params)
        self._gap_omega = 2 * np.pi * np.concatenate(measurement.gap_bins) / (measurement.n_ticks * task.dt_s)
        self._loops: dict[tuple, tuple[np.ndarray, DiscreteLoop]] = {}
        self._noises: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}  # V_y / (rho_0 / f), V_u / rho_m per solution
        self._failed: dict[tuple, OcmError] = {}

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    @property
    def solves(self) -> int:
        """OCM solutions computed so far (each a design and its discrete loop)."""
        return len(self._loops)

    def _section(self, data: dict) -> Section:
        return Section(data, self._where, self._folder)

    def _attention(self, shares: list[float]) -> dict[str, float]:
        """The groups' fractions from the stick-breaking shares (the unshown groups keep theirs)."""
        out, left = dict(self._data.get("attention", {})), self._attention_total
        for g, share in zip(self._groups, shares):
            out[g] = share * left
            left -= out[g]
        if self._groups:
            out[self._groups[-1]] = left
        return out

    def at_ticks(self, theta: tuple[float, ...], ticks: int) -> np.ndarray:
        """f(theta) with the delay at `ticks` whole ticks (theta's own delay ignored)."""
        return self._at_ticks(theta, ticks)[0]

    def _at_ticks(self, theta: tuple[float, ...], ticks: int) -> tuple[np.ndarray, DiscreteLoop]:
        """(the predicted vector, the discrete loop) for theta with the delay at `ticks` whole ticks (cached); the
        OcmError of a point the OCM has no solution at."""
        key = _key(theta, ticks)
        self.prepare([(theta, ticks)])
        if key in self._failed:
            raise self._failed[key]
        return self._loops[key]

    def prepare(self, points: list[tuple[tuple[float, ...], int]]) -> None:
        """Solves the (theta, ticks) of `points` not solved yet (a point the OCM has no solution at keeps its
        error, for `_at_ticks`). Each noise fixed point starts from the nearest solution before the batch
        (`_start`), so that the numbers do not depend on the order a batch is solved in."""
        keys = list(dict.fromkeys(k for k in (_key(*point) for point in points)
                                  if k not in self._loops and k not in self._failed))
        for key, start in [(key, self._start(key)) for key in keys]:
            try:
                vector, loop, noises = self._solve(key, start)
            except OcmError as exc:
                self._failed[key] = exc
                continue
            self._loops[key], self._noises[key] = (vector, loop), noises

    def _solve(self, key: tuple, start: tuple[np.ndarray, np.ndarray] | None):
        """(f, the discrete loop, the noise intensities per unit ratio) at a `_key`, the noise fixed point started
        from intensities per unit ratio (None: the solver's own start)."""
        dt = self.task.dt_s
        data = dict(self._data, observation_noise_ratio_db=key[0], motor_noise_ratio_db=key[1], delay_s=key[-1] * dt,
                    attention=self._attention(list(key[2:-1])))
        params = read_parameters(self._section(data), self.task.context, self._variant)
        ratios = (_observation_ratios(params), params.motor_noise_ratio)
        start = None if start is None else (start[0] * ratios[0], start[1] * ratios[1])
        with np.errstate(invalid="ignore"):  # a diverging noise fixed point ends in an OcmError, not in warnings
            solution = solve(self.plant.model, self.plant.noise_intensity, params, tick_s=dt, start=start)
        pilot = OcmPilot(solution, dt, self.plant.display_offsets([d.name for d in params.displays]))
        loop = discrete_loop(self.plant, pilot.displays, pilot.discrete_system(), dt)
        m = self.measurement
        at = transfer(loop.M, np.hstack([loop.B_e, loop.N]), loop.H)
        log_df, psd = self.responses(loop, m.omega_rad_s, self.plant.disturbance.state_amplitudes, self._gap_omega, at)
        sizes = np.cumsum([b.size for b in m.gap_bins])[:-1]
        gaps = np.stack([[g.mean() for g in np.split(p, sizes)] for p in psd])
        ms = complete(self.plant, mean_squares(loop, at))
        log_score = 0.5 * np.log([ms[s] for s in m.scores])
        vector = layout(log_df, np.log(gaps) + m.gap_log_bias, log_score)
        return vector, loop, (np.diag(solution.V_y) / ratios[0], np.diag(solution.V_u) / ratios[1])

    def _start(self, key: tuple) -> tuple[np.ndarray, np.ndarray] | None:
        """The intensities per unit ratio (V_y,i / (rho_0 / f_i), V_u / rho_m) of the solution nearest `key`, in
        units of TYPICAL_STEP; None before the first."""
        if not self._noises:
            return None
        step = np.array([TYPICAL_STEP["dB"]] * 2 + [TYPICAL_STEP[""]] * (len(key) - 3)
                        + [TYPICAL_STEP["s"] / self.task.dt_s])
        return self._noises[min(self._noises, key=lambda k: float(np.sum(((np.array(k) - key) / step) ** 2)))]

    @property
    def components(self) -> tuple[int, ...]:
        """The noise input of the disturbance filter whose component each forcing sine flies (a filter of one
        noise: 0 for every sine; the pursuit task's: the reference's or the disturbance's)."""
        E = self.task.shaping_filter.E
        return tuple(int(np.argmax(np.abs(g) @ np.abs(E))) for g in self.plant.disturbance.state_amplitudes)

    def responses(self, loop: DiscreteLoop, forced_omega: np.ndarray, forced: np.ndarray, noise_omega: np.ndarray,
                  at=None):
        """ln Y of each pair at `forced_omega` (n_pairs, n), the disturbance's states moving as `forced` there
        ((n, n_d): sines of any amplitude and phase), and the PSDs of the gap signals at `noise_omega`
        (n_gap_signals, n) of a loop (module docstring); `at`: its `transfer` of [B_e, N], when made already."""
        dt, m, nd = loop.dt_s, self.measurement, loop.B_e.shape[1]
        row = {n: i for i, n in enumerate(loop.names)}
        pairs = [(row[e], row[u]) for e, u in m.pairs]
        gaps = [row[s] for s in m.gap_signals]
        at = transfer(loop.M, np.hstack([loop.B_e, loop.N]), loop.H) if at is None else at
        amp = forced_amplitudes(loop, at, forced_omega, forced)
        log_df = np.stack([np.log(amp[:, u] / amp[:, e]) for e, u in pairs])
        T = np.stack([at(np.exp(1j * w * dt))[gaps, nd:] + loop.J[gaps] for w in noise_omega])
        return log_df, dt * np.sum(np.abs(T) ** 2, axis=-1).T

    def forced_dft(self, theta: tuple[float, ...]) -> np.ndarray:
        """|E_k| and |U_k| of each pair under the run's sines (n_pairs, 2, n_harmonics) at the measurement's DFT bins,
        N |A_k| / 2 for the loop's steady-state amplitude A_k of a sine (its delay at the nearest tick)."""
        loop = self._at_ticks(theta, int(round(theta[2] / self.task.dt_s)))[1]
        m = self.measurement
        amp = forced_amplitudes(loop, transfer(loop.M, loop.B_e, loop.H), m.omega_rad_s,
                                self.plant.disturbance.state_amplitudes)
        row = {n: i for i, n in enumerate(loop.names)}
        return m.n_ticks * np.abs(np.stack([amp[:, [row[e], row[u]]].T for e, u in m.pairs])) / 2

    def score_covariance(self, theta: tuple[float, ...]) -> np.ndarray:
        """Covariance of the measured ln sigma of the scores (from the mean of R replicas' mean squares) under the
        model at theta (its delay at the nearest tick), exact for the window of N ticks: with y = f + z per score
        term (f the periodic response to the sines, z the stationary response to the pilot's noises), per replica

            cov(ms_s, ms_t) = (1/N^2) sum_{|d|<N} (N - |d|) [2 R_st(d)^2 + 4 R_st(d) c_st(d)],

        R_st(d) = E[z_s,n+d z_t,n] = H_s M^(d-1) (M P H_t' + N J_t') for d >= 1 (P = M P M' + N N'),
        c_st(d) = sum_k Re(A_s,k conj(A_t,k) e^{j w_k d dt}) / 2 for the forced amplitudes A; the root sums of squares
        add their terms, and cov(ln sigma_i, ln sigma_j) = cov(ms_i, ms_j) / (4 ms_i ms_j R)."""
        loop = self._at_ticks(theta, int(round(theta[2] / self.task.dt_s)))[1]
        m, signals = self.measurement, self.task.signals
        terms = signals.mean_square_terms(m.scores)
        rows = [loop.names.index(t) for t in terms]
        H, J = loop.H[rows], loop.J[rows]
        n = m.n_ticks
        P = discrete_lyapunov(loop.M, loop.N @ loop.N.T)
        at = transfer(loop.M, loop.B_e, H)
        A = np.stack([at(np.exp(1j * w * loop.dt_s)) @ gk + loop.J_e[rows] @ gk
                      for w, gk in zip(m.omega_rad_s, self.plant.disturbance.state_amplitudes)])  # (sines, terms)
        lags = np.arange(n)
        turn = np.exp(1j * np.outer(lags, m.omega_rad_s) * loop.dt_s)  # (lags, sines)
        c = 0.5 * np.einsum("ks,kt,dk->dst", A, A.conj(), turn).real
        k = len(terms)
        R = np.zeros((n, k, k))
        R[0] = H @ P @ H.T + J @ J.T
        V = [loop.M @ P @ H.T + loop.N @ J.T]
        for _ in range(LAG_BLOCK - 1):
            V.append(loop.M @ V[-1])
        V = np.hstack(V)  # M^i (M P H' + N J'), i < LAG_BLOCK: a block of lags at a time
        M_block = np.linalg.matrix_power(loop.M, LAG_BLOCK)
        for first in range(1, n, LAG_BLOCK):
            R[first:first + LAG_BLOCK] = (H @ V).reshape(k, LAG_BLOCK, k).transpose(1, 0, 2)[:n - first]
            V = M_block @ V
        weight = (n - lags)[:, None, None] * np.where(lags == 0, 1.0, 2.0)[:, None, None] / n**2  # +-d folded
        R_t, c_t = R.transpose(0, 2, 1), c.transpose(0, 2, 1)
        folded = np.where(lags[:, None, None] == 0, 2 * R**2 + 4 * R * c, R**2 + R_t**2 + 2 * (R * c + R_t * c_t))
        cov_terms = np.sum(weight * folded, axis=0)
        B = np.array([[1.0 if t in signals.mean_square_terms((s,)) else 0.0 for t in terms] for s in m.scores])
        every = complete(self.plant, mean_squares(loop, transfer(loop.M, np.hstack([loop.B_e, loop.N]), loop.H)))
        ms = B @ np.array([every[t] for t in terms])
        return B @ cov_terms @ B.T / (4 * np.outer(ms, ms) * m.n_replicas)

    def _bracket(self, delay_s: float) -> tuple[int, float]:
        """(d, fraction): tau = (d + fraction) dt, fraction in [0, 1)."""
        position = delay_s / self.task.dt_s
        d = int(np.floor(position + 1e-9))
        return d, max(position - d, 0.0)

    def predict(self, theta: tuple[float, ...]) -> np.ndarray:
        """f(theta), interpolated between the whole-tick delays (phases along their wrapped difference)."""
        d, fraction = self._bracket(theta[2])
        f0 = self._at_ticks(theta, d)[0]
        return f0 + fraction * self.delay_slope(theta) * self.task.dt_s if fraction else f0

    def delay_slope(self, theta: tuple[float, ...]) -> np.ndarray:
        """df/dtau between the two ticks around theta's delay."""
        d, _ = self._bracket(theta[2])
        f0, f1 = self._at_ticks(theta, d)[0], self._at_ticks(theta, d + 1)[0]
        step = f1 - f0
        phases = self.measurement.phase_rows
        step[phases] = wrap(step[phases])
        return step / self.task.dt_s

    def curves(self, theta: tuple[float, ...], omega: np.ndarray, component: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """ln Y of each pair (n_pairs, n) under the disturbance filter's noise input `component` (`components`) and
        the gap signals' PSDs (n_gap_signals, n) at `omega`, interpolated between the ticks around theta's delay
        as `predict` is."""
        d, fraction = self._bracket(theta[2])
        forced = self.task.shaping_filter.state_responses(omega)[..., component]
        (y0, p0), (y1, p1) = (self.responses(self._at_ticks(theta, k)[1], omega, forced, omega) for k in (d, d + 1))
        step = y1 - y0
        step.imag = wrap(step.imag)
        return y0 + fraction * step, p0 * (p1 / p0) ** fraction


def forced_amplitudes(loop: DiscreteLoop, at, omega: np.ndarray, forced: np.ndarray) -> np.ndarray:
    """(n_omega, n_signals): the loop's steady-state complex amplitude of every signal under a sine of the disturbance
    states `forced` ((n_omega, n_d)) at each omega; `at`: the loop's `transfer` of B_e first (of [B_e, N] too)."""
    nd = loop.B_e.shape[1]
    return np.stack([at(np.exp(1j * w * loop.dt_s))[:, :nd] @ g + loop.J_e @ g for w, g in zip(omega, forced)])


def _key(theta: tuple[float, ...], ticks: int) -> tuple:
    """A solution's cache key: theta without its delay, then the whole ticks of delay."""
    return (*theta[:2], *theta[3:], ticks)


def mean_squares(loop: DiscreteLoop, at) -> dict[str, float]:
    """`DiscreteLoop.mean_squares`, each sine's response through `at`, the loop's `transfer` of [B_e, N] (one
    Hessenberg solve each)."""
    P = discrete_lyapunov(loop.M, loop.N @ loop.N.T)
    ms = np.einsum("ij,jk,ik->i", loop.H, P, loop.H) + np.einsum("ij,ij->i", loop.J, loop.J)
    nd = loop.B_e.shape[1]
    for w, g in zip(loop.sines_omega, loop.sine_amplitudes):
        ms = ms + np.abs(at(np.exp(1j * w * loop.dt_s))[:, :nd] @ g + loop.J_e @ g) ** 2 / 2
    return dict(zip(loop.names, np.maximum(ms, 0.0).tolist()))


def _observation_ratios(params: OcmParameters) -> np.ndarray:
    """rho_0 / f_i of each display (`solver`: V_y,i = c (rho_0 / f_i) sigma_yi^2 / N_i^2)."""
    return np.array([params.observation_noise_ratio / d.attention for d in params.displays])


def transfer(M: np.ndarray, B: np.ndarray, C: np.ndarray):
    """z -> C (zI - M)^-1 B for many z: M = Q H Q' reduced once to Hessenberg form, so that each z costs one
    banded solve (one subdiagonal, LAPACK gbsv: O(n^2) instead of O(n^3))."""
    n = M.shape[0]
    H, Q = scipy.linalg.hessenberg(M, calc_q=True)
    B_q, C_q = (Q.T @ B).astype(complex), C @ Q
    i, j = np.nonzero(np.triu(np.ones((n, n), bool), -1))
    band = np.zeros((n + 2, n), complex)  # gbsv's storage, kl = 1, ku = n - 1: band[n + i - j, j] = (zI - H)[i, j]
    band[n + i - j, j] = -H[i, j]
    gbsv, = scipy.linalg.get_lapack_funcs(("gbsv",), (band,))

    def at(z: complex) -> np.ndarray:
        ab = band.copy()
        ab[n] += z
        _, _, x, info = gbsv(1, n - 1, ab, B_q, overwrite_ab=True)
        if info:
            raise NumericalError(f"the discrete loop has a pole on the unit circle at z = {z:.6g}")
        return C_q @ x

    return at


@dataclass(frozen=True)
class FittedParameter:
    name: str
    unit: str
    nominal: float
    estimate: float
    se: float       # nan when held
    ci: tuple[float, float]                       # Wald: estimate +- t se
    fixed: bool
    at_bound: bool
    bounds: tuple[float, float]
    profile: tuple[float | None, float | None]    # the profile-likelihood interval; None: open, to the bound
    threshold: float                              # D_i: the rise of chi2 that bounds the profile interval
    confounded: tuple[tuple[str, float], ...]     # (another parameter, correlation) past CORRELATION_BOUND

    @property
    def flat(self) -> bool:
        """The profile stays under its threshold over the whole bounded range."""
        return not self.fixed and self.profile == (None, None)

    @property
    def identifiable(self) -> bool:
        return self.fixed or not (self.flat or self.confounded)


@dataclass(frozen=True)
class OcmFit:
    """The fitted parameters, the fit's chi-square, and the measurement beside the fitted prediction."""

    task_title: str
    measurement: Measurement
    parameters: tuple[FittedParameter, ...]
    theta: tuple[float, ...]          # every parameter, held ones included, in `OcmRunModel.parameters` order
    fitted: np.ndarray                # f(theta) at the estimate
    residuals: np.ndarray             # (m - f) / se; nan where unused (`used`)
    covariance: np.ndarray            # of the measurement's used entries, as fitted
    raised: dict[str, float]          # scores whose standard error the OCM's window statistics raised, by how much
    chi2: float
    dof: float                        # nu = E[chi2] under the error model
    scale: float                      # max(1, chi2 / nu): the covariance's inflation
    correlation: np.ndarray           # of the free parameters' estimates (the sandwich's)
    solves: int
    evaluations: int
    wall_s: float
    used: np.ndarray                  # the measurement's entries fitted (`Measurement.used` less `left_out`)
    #: (pair, omega) of the harmonics left out: the fitted loop's forced e or u not above the remnant there
    #: (`Measurement.unresolved`)
    left_out: tuple[tuple[tuple[str, str], float], ...] = ()

    @property
    def reduced_chi2(self) -> float:
        return self.chi2 / self.dof

    def residual_summary(self) -> dict[str, tuple[int, int, float, float]]:
        """Per block of the measurement: (entries used, entries, RMS and largest |r| of the normalised residuals)."""
        out = {}
        for name, block in self.measurement.blocks.items():
            r = self.residuals[block]
            kept = r[np.isfinite(r)]
            if kept.size:
                out[name] = (kept.size, r.size, float(np.sqrt(np.mean(kept ** 2))), float(np.max(np.abs(kept))))
        return out

    def fitted_scores(self) -> dict[str, float]:
        """The fitted OCM's RMS of each score."""
        block = self.measurement.blocks["scores"]
        return dict(zip(self.measurement.scores, np.exp(self.fitted[block]).tolist()))


def fit(task: Task, measurement: Measurement, fix: tuple[str, ...] = ()) -> tuple[OcmFit, OcmRunModel]:
    """The OCM's parameters fitted to `measurement` (module docstring); `fix` names parameters held at the task's
    values. Under the run's own spectrum (`Measurement.error_model` "spectrum"), a score whose standard error
    the fitted OCM's exact window statistics (`OcmRunModel.score_covariance`) put higher is given that one, and
    the fit repeated from the first estimate."""
    t0 = time.perf_counter()
    with one_blas_thread():  # its products are small: a second thread only adds contention
        model = OcmRunModel(task, measurement)
        result = _Fit(model, fix).run(t0)
    return result, model


class _Fit:
    """The weighted least squares of one fit, over x: the free parameters (module docstring)."""

    def __init__(self, model: OcmRunModel, fix: tuple[str, ...]):
        unknown = [f for f in fix if f not in model.names]
        if unknown:
            raise ConfigError(f"cannot hold {', '.join(map(repr, unknown))}: the parameters are "
                              f"{', '.join(model.names)}")
        self.model, m = model, model.measurement
        self.free = [i for i, name in enumerate(model.names) if name not in fix]
        if not self.free:
            raise ConfigError("every parameter is held: nothing to fit")
        self.nominal = np.array([p.nominal for p in model.parameters])
        self.lower, self.upper = (np.array([p.bounds[k] for p in model.parameters])[self.free] for k in (0, 1))
        self.scales = np.array([TYPICAL_STEP[model.parameters[i].unit] for i in self.free])
        self.delay = self.free.index(2) if 2 in self.free else None  # delay_s among x
        self.shares = np.array([model.parameters[i].unit == "" for i in self.free])
        self.steps = np.where(self.shares, SHARE_STEP, self.scales)  # typical changes of y (`search`)
        self.use(m.used)
        self.evaluations = 0

    def use(self, used: np.ndarray) -> np.ndarray:
        """Fit the measurement's entries `used` (a mask of its vector)."""
        m = self.model.measurement
        self.used, self.values, self.phases = used, m.values[used], m.phase_rows[used]
        return used

    def search(self, x: np.ndarray) -> np.ndarray:
        """The profiles' coordinates y: x, the attention shares' logits."""
        y = x.copy()
        y[self.shares] = logit(x[self.shares])
        return y

    def natural(self, y: np.ndarray) -> np.ndarray:
        x = y.copy()
        x[self.shares] = expit(y[self.shares])
        return x

    def slope(self, x: np.ndarray) -> np.ndarray:
        """dx/dy."""
        return np.where(self.shares, x * (1 - x), 1.0)

    def theta(self, x: np.ndarray) -> tuple[float, ...]:
        theta = self.nominal.copy()
        theta[self.free] = x
        return tuple(theta.tolist())

    def points(self, x: np.ndarray) -> list[tuple[tuple[float, ...], int]]:
        """The solutions r(x) needs: the ticks around the delay (one on a tick)."""
        theta = self.theta(x)
        d, fraction = self.model._bracket(theta[2])
        return [(theta, d)] + ([(theta, d + 1)] if fraction else [])

    def pair(self, x: np.ndarray) -> list[tuple[tuple[float, ...], int]]:
        """The solutions the delay's column at x needs: the ticks around the delay."""
        theta = self.theta(x)
        d = self.model._bracket(theta[2])[0]
        return [(theta, d), (theta, d + 1)]

    def on_tick(self, x: np.ndarray) -> np.ndarray:
        """x with a free delay at its nearest whole tick."""
        x = x.copy()
        if self.delay is not None:
            x[self.delay] = round(x[self.delay] / self.model.task.dt_s) * self.model.task.dt_s
        return x

    def residuals(self, x: np.ndarray, se: np.ndarray) -> np.ndarray:
        self.evaluations += 1
        self.model.prepare(self.points(x))
        r = self.values - self.model.predict(self.theta(x))[self.used]
        r[self.phases] = wrap(r[self.phases])
        return r / se

    def delay_column(self, x: np.ndarray, se: np.ndarray) -> np.ndarray:
        """dr/dtau: the interpolation's exact slope."""
        return -self.model.delay_slope(self.theta(x))[self.used] / se

    def jacobian(self, x: np.ndarray, se: np.ndarray, columns: list[int] | None = None) -> np.ndarray:
        """dr/dx (its `columns`, default all; the others nan): the delay's from the interpolation, the others by
        forward differences at the tick nearest the delay (between ticks the derivatives change by O(dt)), solved
        as one batch (`needs`)."""
        theta, m = self.theta(x), self.model.measurement
        self.model.prepare(self.needs(x, columns))
        tick, moved = self._moved(x, columns)
        f0 = self.model.at_ticks(theta, tick)
        J = np.full((self.values.size, len(self.free)), np.nan)
        for j in range(len(self.free)) if columns is None else columns:
            if j == self.delay:
                J[:, j] = self.delay_column(x, se)
                continue
            d = self.model.at_ticks(moved[j], tick) - f0
            d[m.phase_rows] = wrap(d[m.phase_rows])
            J[:, j] = -d[self.used] / (moved[j][self.free[j]] - theta[self.free[j]]) / se
        return J

    def needs(self, x: np.ndarray, columns: list[int] | None = None) -> list[tuple[tuple[float, ...], int]]:
        """The solutions r(x) and `jacobian(x, columns)` need."""
        tick, moved = self._moved(x, columns)
        return self.points(x) + (self.pair(x) if self.delay is not None else []) + [(self.theta(x), tick)] + [
            (t, tick) for t in moved.values()]

    def _moved(self, x: np.ndarray, columns: list[int] | None) -> tuple[int, dict[int, tuple[float, ...]]]:
        """(the tick nearest the delay, theta moved by each forward difference of `columns` but the delay's)."""
        theta = self.theta(x)
        moved = {}
        for j in range(len(self.free)) if columns is None else columns:
            if j != self.delay:
                i = self.free[j]
                step = DB_STEP if self.model.parameters[i].unit == "dB" else ATTENTION_STEP
                moved[j] = list(theta)
                moved[j][i] += step if theta[i] + step <= self.upper[j] else -step
                moved[j] = tuple(moved[j])
        return int(round(theta[2] / self.model.task.dt_s)), moved

    def minimise(self, x0: np.ndarray, se: np.ndarray):
        return optimize.least_squares(self.residuals, x0, jac=self.jacobian, bounds=(self.lower, self.upper),
                                      x_scale=self.scales, xtol=1e-3, ftol=1e-4, gtol=1e-8, args=(se,))

    def run(self, t0: float) -> OcmFit:
        model, measurement = self.model, self.model.measurement
        used = self.used
        scores = np.zeros(used.size, bool)
        scores[measurement.blocks["scores"]] = True
        scores = scores[used]
        covariance = measurement.covariance[np.ix_(used, used)]
        result = self.minimise(np.clip(self.nominal[self.free], self.lower, self.upper), np.sqrt(np.diag(covariance)))
        n_h = len(measurement.harmonics)
        fitted_df = np.stack([used[2 * p * n_h:(2 * p + 1) * n_h] for p in range(len(measurement.pairs))])
        unresolved = measurement.unresolved(model.forced_dft(self.theta(result.x))) & fitted_df
        if unresolved.any():  # the first-order error model does not hold there: left out, and the fit repeated
            used = self.use(measurement.without(unresolved))
            scores = np.zeros(measurement.values.size, bool)
            scores[measurement.blocks["scores"]] = True
            scores = scores[used]
            covariance = measurement.covariance[np.ix_(used, used)]
            result = self.minimise(result.x, np.sqrt(np.diag(covariance)))
        raised = {}
        if measurement.error_model == "spectrum":
            factor = np.ones(covariance.shape[0])
            factor[scores] = np.sqrt(np.maximum(np.diag(model.score_covariance(self.theta(result.x)))
                                                / np.diag(covariance)[scores], 1))
            raised = {s: float(f) for s, f in zip(measurement.scores, factor[scores]) if f > 1}
            if raised:
                covariance = covariance * np.outer(factor, factor)
                result = self.minimise(result.x, np.sqrt(np.diag(covariance)))
        se = np.sqrt(np.diag(covariance))
        x = result.x
        theta = self.theta(x)
        r, J = result.fun, self.jacobian(x, se)
        corr = covariance / np.outer(se, se)
        A_inv = np.linalg.pinv(J.T @ J)
        cov = A_inv @ J.T @ corr @ J @ A_inv
        dof = float(np.trace(corr) - np.trace(J @ A_inv @ J.T @ corr))
        chi2 = float(r @ r)
        scale = max(1.0, chi2 / dof)
        t = stdtrit(max(dof, 1.0), 0.5 + LEVEL / 2)
        sd = np.sqrt(np.diag(cov) * scale)
        correlation = cov / np.sqrt(np.outer(np.diag(cov), np.diag(cov)))
        thresholds = t ** 2 * scale * np.diag(cov) / np.diag(A_inv)
        profile = self.profiles(x, r, J, se, thresholds)
        flat = [profile[j] == (None, None) for j in range(len(x))]
        sd[flat] = np.inf  # the curvature at the estimate bounds it not (pinv gave its direction none) ...
        correlation[flat, :] = correlation[:, flat] = np.nan  # ... nor correlates it
        np.fill_diagonal(correlation, 1.0)
        fitted = []
        for i, p in enumerate(model.parameters):
            if i not in self.free:
                held = (p.nominal, p.nominal)
                fitted.append(FittedParameter(p.name, p.unit, p.nominal, p.nominal, float("nan"), held, True, False,
                                              p.bounds, held, float("nan"), ()))
                continue
            j = self.free.index(i)
            confounded = tuple((model.names[self.free[k]], float(correlation[j, k])) for k in range(len(self.free))
                               if k != j and not flat[j] and not flat[k] and abs(correlation[j, k]) > CORRELATION_BOUND)
            fitted.append(FittedParameter(p.name, p.unit, p.nominal, theta[i], float(sd[j]),
                                          (theta[i] - t * sd[j], theta[i] + t * sd[j]), False,
                                          bool(result.active_mask[j] != 0), p.bounds, profile[j], float(thresholds[j]),
                                          confounded))
        residual = np.full(used.size, np.nan)
        residual[used] = r
        left_out = tuple((measurement.pairs[p], float(measurement.omega_rad_s[k])) for p, k in zip(*np.nonzero(unresolved)))
        return OcmFit(model.task.title, measurement, tuple(fitted), theta, model.predict(theta), residual, covariance,
                      raised, chi2, dof, scale, correlation, model.solves, self.evaluations, time.perf_counter() - t0,
                      used, left_out)

    def profiles(self, x: np.ndarray, r: np.ndarray, J: np.ndarray, se: np.ndarray, thresholds: np.ndarray):
        """Each free parameter's profile-likelihood interval (lower, upper; None: open). A parameter the linear
        model puts under its threshold at both bounds (the others at the estimate) is tried there: where r is too,
        its profile is flat, and it stays at its estimate while the others' are searched. The endpoints' searches
        (`_endpoint`) run side by side: each step's evaluations are solved as one batch."""
        y, J_y = self.search(x), J * self.slope(x)
        ends = {}
        for j in range(len(x)):
            if all(np.sum((r + J_y[:, j] * (self.search(bound)[j] - y[j])) ** 2) < r @ r + thresholds[j]
                   for bound in (self.lower, self.upper)):
                ends[j] = [np.where(np.arange(len(x)) == j, bound, x) for bound in (self.lower, self.upper)]
        self.model.prepare([point for pair in ends.values() for end in pair for point in self.points(end)])
        flat = [j for j, pair in ends.items() if all(self._below(end, se, r @ r + thresholds[j]) for end in pair)]
        model = _Quadratic(y, r, J_y, self.steps, *self.solved(se), r @ r + thresholds.max())
        searches = {(j, side): self._endpoint(j, side, y, r, J_y, se, thresholds[j], model, flat)
                    for j in range(len(x)) if j not in flat for side in (0, 1)}
        wanted, found = {}, {}

        def advance(k, sent):
            try:
                wanted[k] = searches[k].send(sent)
            except StopIteration as done:
                wanted.pop(k, None)
                found[k] = done.value

        for k in searches:
            advance(k, None)
        while wanted:
            self.model.prepare([point for x_k, columns in wanted.values()
                                for point in (self.points(self.on_tick(x_k)) if columns is None
                                              else self.needs(x_k, columns))])
            for k, (x_k, columns) in list(wanted.items()):
                try:
                    sent = (self.residuals(self.on_tick(x_k), se) if columns is None
                            else (self.residuals(x_k, se), self.jacobian(x_k, se, columns)))
                except OcmError:
                    sent = None
                advance(k, sent)
        return [(None, None) if j in flat else (found[j, 0], found[j, 1]) for j in range(len(x))]

    def _below(self, x: np.ndarray, se: np.ndarray, level: float) -> bool:
        """chi2 at x is under `level` (False where the OCM has no solution)."""
        try:
            r = self.residuals(x, se)
        except OcmError:
            return False
        return r @ r < level

    def solved(self, se: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(y, r) at every solution so far, each at its whole ticks of delay."""
        Y, R = [], []
        for key, (f, _) in self.model._loops.items():
            theta = np.array((*key[:2], key[-1] * self.model.task.dt_s, *key[2:-1]))
            r = self.values - f[self.used]
            r[self.phases] = wrap(r[self.phases])
            Y.append(self.search(theta[self.free]))
            R.append(r / se)
        return np.array(Y), np.array(R)

    def _endpoint(self, j: int, side: int, y0: np.ndarray, r: np.ndarray, J: np.ndarray, se: np.ndarray,
                  threshold: float, model: _Quadratic, held: list[int]):
        """The profile's limit of x_j on `side` (0 lower, 1 upper; None: open, the profile under its threshold at
        the bound; nan: not found in PROFILE_STEPS) from the estimate y0 (r, J = dr/dy there), searched in the
        coordinates y (module docstring). A generator: it yields (x, None) to be sent r there with the delay at
        its nearest tick, or (x, columns) to be sent r and J with those columns exact."""
        low, high, y = self.search(self.lower), self.search(self.upper), y0
        bound = (low, high)[side][j]
        if y[j] == bound:
            return None
        o = [k for k in range(len(y)) if k != j and k not in held]
        target, tol = r @ r + threshold, PROFILE_TOL * threshold

        def rest(y, r, J, move_j):
            """The others' bounded Gauss-Newton step with y_j moved by `move_j` (damped by RIDGE: a direction r does
            not see stays put), and the decrease it promises."""
            fit = optimize.lsq_linear(np.vstack([J[:, o] * self.steps[o], np.sqrt(RIDGE) * np.eye(len(o))]),
                                      np.concatenate([-(r + J[:, j] * move_j), np.zeros(len(o))]),
                                      bounds=((low[o] - y[o]) / self.steps[o], (high[o] - y[o]) / self.steps[o]))
            return fit.x * self.steps[o], r @ r - 2 * fit.cost

        def towards(y, r, J):
            """y stepped to where the linear model's profile (over the others' bounded steps, `rest`: convex in y_j)
            meets the target: outwards where it is under it at y, else inwards from y, towards the estimate (to
            the model's minimum where it stays over)."""
            def excess(move_j):
                return r @ r - rest(y, r, J, move_j)[1] - target

            far, xtol = bound - y[j], MODEL_TOL * self.steps[j]
            if excess(0.0) <= 0:
                move_j = far if excess(far) <= 0 else optimize.brentq(excess, 0.0, far, xtol=xtol)
            else:
                lowest = optimize.minimize_scalar(excess, bounds=sorted((y0[j] - y[j], 0.0)), method="bounded",
                                                  options={"xatol": xtol}).x
                move_j = optimize.brentq(excess, lowest, 0.0, xtol=xtol) if excess(lowest) < 0 else lowest
            y_new = y.copy()
            y_new[j] = bound if move_j == far else y[j] + move_j
            y_new[o] += rest(y, r, J, move_j)[0]
            return y_new

        # the first step on the quadratic model, at most TRUST times as far as the linear one
        y_next, first = y, towards(y, r, J)
        for _ in range(MODEL_STEPS):
            y_next, y_old = towards(y_next, model.r(y_next), model.J(y_next)), y_next
            if np.all(np.abs(y_next - y_old) <= MODEL_TOL * self.steps):
                break
        far = np.linalg.norm((y_next - y) / self.steps) / max(np.linalg.norm((first - y) / self.steps), 1e-300)
        y_next = y + (y_next - y) * min(1.0, TRUST / far) if far else first
        exact, columns = False, o  # exact: the columns of J they take (x_j's too once a check failed or it stalled)
        for _ in range(PROFILE_STEPS):
            x_next = self.natural(y_next)
            sent = yield x_next, (columns if exact else None)
            if sent is None:  # the OCM has no solution there: half the step
                y_next = (y + y_next) / 2
                continue
            if exact:
                r_next, J_exact = sent
            else:
                r_next = sent
                if self.delay is not None:  # the delay's offset from its tick, along its column
                    r_next = r_next + (x_next - self.on_tick(x_next))[self.delay] * J[:, self.delay]
            move = (y_next - y) / self.steps
            if move.any():  # Broyden's update
                J = J + np.outer(r_next - r - J @ (y_next - y), move / self.steps) / (move @ move)
            if exact:
                J[:, columns] = (J_exact * self.slope(x_next))[:, columns]
            y_last, y, r = y, y_next, r_next
            left = rest(y, r, J, 0.0)[1]
            done = left <= tol and (abs(r @ r - target) <= tol or (y[j] == bound and r @ r < target))
            if done and exact:
                return float(x_next[j]) if abs(r @ r - target) <= tol else None
            y_next = y if done else towards(y, r, J)
            stalled = abs(y_next[j] - y[j]) + abs(y[j] - y_last[j]) < STALL * abs(y[j] - y0[j]) and left <= tol
            columns = o + [j] if exact or stalled else columns
            exact = exact or done or stalled  # from its first convergence (or stall) on, every evaluation is exact
        return float("nan")


class _Quadratic:
    """A model of r about the estimate y0: r(y) = r0 + J0 (y - y0) + sum_{a<=b} c_ab d_a d_b, d = (y - y0) / steps,
    the c_ab fitted by least squares to the (y, r) given, each weighted by min(1, level / r'r): a point far past
    the thresholds counts less."""

    def __init__(self, y0: np.ndarray, r0: np.ndarray, J0: np.ndarray, steps: np.ndarray, Y: np.ndarray,
                 R: np.ndarray, level: float):
        self.y0, self.r0, self.J0, self.steps = y0, r0, J0, steps
        self.pairs = [(a, b) for a in range(y0.size) for b in range(a, y0.size)]
        D = (Y - y0) / steps
        w = np.sqrt(np.minimum(1.0, level / np.sum(R ** 2, axis=1)))[:, None]
        self.c = np.linalg.lstsq(w * np.stack([D[:, a] * D[:, b] for a, b in self.pairs], axis=1),
                                 w * (R - r0 - (Y - y0) @ J0.T), rcond=None)[0]

    def r(self, y: np.ndarray) -> np.ndarray:
        d = (y - self.y0) / self.steps
        return self.r0 + self.J0 @ (y - self.y0) + np.array([d[a] * d[b] for a, b in self.pairs]) @ self.c

    def J(self, y: np.ndarray) -> np.ndarray:
        d = (y - self.y0) / self.steps
        grad = np.zeros((len(self.pairs), d.size))  # d(d_a d_b)/dd
        for k, (a, b) in enumerate(self.pairs):
            grad[k, a] += d[b]
            grad[k, b] += d[a]
        return self.J0 + (self.c.T @ grad) / self.steps
