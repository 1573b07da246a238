"""The OCM fitted to a run: its free parameters estimated from the run's measurement (`simpilot.measurement`:
scores, describing function at the forcing harmonics, remnant between them) by weighted nonlinear least
squares, with confidence intervals.

Parameters theta, in natural coordinates: observation_noise_ratio_db, motor_noise_ratio_db, delay_s and, where
the task shares visual attention among G > 1 groups of its displays ([pilots.ocm.attention]), attention_GROUP
for the first G - 1: the share of the attention left by the groups before it (with two groups, the first
group's fraction). Each theta is set in the task's [pilots.ocm] and read by its own reading
(`reading.read_parameters`, the task's pilot variant included), and the OCM is designed on the task's design
plant (`block.design`).

The prediction f(theta) of the measurement is the exact discrete loop the simulation runs, the plant at dt
closed by the OCM realisation's `discrete_system()` (`closed_loop.discrete_loop`: s[k+1] = M s + N n + B_e x_d,
signal = H s + J n + J_e x_d), so that a run flown by the OCM is predicted without model bias (the continuous
OCM differs from it by 1-2 % at dt = 0.01 s):

* Y(w) = u / e of the loop's steady-state responses to a sine of the disturbance filter's state response g(w)
  at w: s = (zI - M)^-1 B_e g, signal = H s + J_e g, z = e^{j w dt}: what U_k / E_k estimates in the closed
  loop, cross-axis coupling included;
* gap PSDs: dt |T(z)|^2 summed over the noises, T = H (zI - M)^-1 N + J the loop's response to the pilot's unit
  observation and motor noises, averaged over each gap's bins, plus `Measurement.gap_log_bias`;
* scores: the loop's stationary mean squares (`DiscreteLoop.mean_squares`) with the operating point and the
  root sums of squares (`prediction.complete`).

The realisation's delay is a whole number of ticks: between d = floor(tau / dt) and d + 1 the predictions
(log-magnitudes, phases, logs) are interpolated linearly in tau; they are exact at the ticks.

Fit: residuals r_i = (m_i - f_i(theta)) / se_i (phases wrapped), minimised by `scipy.optimize.least_squares`
within bounds (delay 0.05-0.5 s; ratios -40..0 dB, reaching 10 dB past a task's value outside them; attention
shares 0.02-0.98) from the task's values. Jacobian: forward differences of the solved model (DB_STEP,
ATTENTION_STEP), the delay's the interpolation's exact slope. The residuals are correlated (the scores share
the describing function's and the gaps' bins, u's and e's gaps are coherent), so with J the Jacobian of r,
A = J'J and R_c their correlation (`Measurement.covariance`): Cov(theta) = A^-1 J' R_c J A^-1 (the sandwich;
the Gauss-Newton A^-1 when R_c = I), times chi2 / nu when that exceeds 1, nu = tr((I - J A^-1 J') R_c) being
E[chi2] (n - p for independent residuals); 95 % intervals theta +- t_{0.975, nu} sqrt(Cov_ii). Under the run's
own spectrum a score's standard error is raised to the fitted OCM's exact window statistics where those are
larger (`OcmRunModel.score_covariance`: a spectrum the window does not resolve), and the fit repeated.
The fit runs BLAS on one thread (its products are small); on the F-14 task an OCM solution and its loop take
~0.2 s, on the laboratory task ~20 ms.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from scipy import optimize
from scipy.special import stdtrit
from threadpoolctl import threadpool_limits

from ...catalogue import FITTED_PARAMETERS
from ...closed_loop import DiscreteLoop, discrete_loop
from ...config import Section
from ...errors import ConfigError, NumericalError
from ...linear.discrete import discrete_lyapunov
from ...measurement import Measurement, layout, wrap
from ...prediction import complete
from ...task import Task
from .block import design
from .reading import read_parameters

#: forward-difference steps of the Jacobian: large against the noise fixed point's tolerance (1e-6 in log
#: intensity: `solver.FIXED_POINT_TOL`), small against the curvature of the predictions
DB_STEP, ATTENTION_STEP = 0.05, 0.005
DELAY_BOUNDS_S = (0.05, 0.5)
RATIO_BOUNDS_DB = (-40.0, 0.0)
ATTENTION_BOUNDS = (0.02, 0.98)
#: a ratio's bounds reach this far past a task value that lies outside RATIO_BOUNDS_DB
RATIO_MARGIN_DB = 10.0
LEVEL = 0.95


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
        """(the predicted vector, the discrete loop) for theta with the delay at `ticks` whole ticks (cached)."""
        key = (*theta[:2], *theta[3:], ticks)
        if key not in self._loops:
            dt = self.task.dt_s
            data = dict(self._data, observation_noise_ratio_db=theta[0], motor_noise_ratio_db=theta[1],
                        delay_s=ticks * dt, attention=self._attention(list(theta[3:])))
            pilot = design(self.plant, read_parameters(self._section(data), self.task.context, self._variant), dt)
            loop = discrete_loop(self.plant, pilot.displays, pilot.discrete_system(), dt)
            m = self.measurement
            log_df, psd = self.responses(loop, m.omega_rad_s, self._gap_omega)
            sizes = np.cumsum([b.size for b in m.gap_bins])[:-1]
            gaps = np.stack([[g.mean() for g in np.split(p, sizes)] for p in psd])
            ms = complete(self.plant, loop.mean_squares())
            log_score = 0.5 * np.log([ms[s] for s in m.scores])
            self._loops[key] = (layout(log_df, np.log(gaps) + m.gap_log_bias, log_score), loop)
        return self._loops[key]

    def responses(self, loop: DiscreteLoop, forced_omega: np.ndarray, noise_omega: np.ndarray):
        """ln Y of each pair at `forced_omega` (n_pairs, n) and the PSDs of the gap signals at `noise_omega`
        (n_gap_signals, n) of a loop (module docstring)."""
        dt, m, nd = loop.dt_s, self.measurement, loop.B_e.shape[1]
        row = {n: i for i, n in enumerate(loop.names)}
        pairs = [(row[e], row[u]) for e, u in m.pairs]
        gaps = [row[s] for s in m.gap_signals]
        at = transfer(loop.M, np.hstack([loop.B_e, loop.N]), loop.H)
        g = self.task.shaping_filter.state_response(forced_omega)  # (n, n_d): sines of any amplitude and phase
        amp = np.stack([at(np.exp(1j * w * dt))[:, :nd] @ gw + loop.J_e @ gw for w, gw in zip(forced_omega, g)])
        log_df = np.stack([np.log(amp[:, u] / amp[:, e]) for e, u in pairs])
        T = np.stack([at(np.exp(1j * w * dt))[gaps, nd:] + loop.J[gaps] for w in noise_omega])
        return log_df, dt * np.sum(np.abs(T) ** 2, axis=-1).T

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
        R = np.zeros((n, len(terms), len(terms)))
        R[0] = H @ P @ H.T + J @ J.T
        W = loop.M @ P @ H.T + loop.N @ J.T
        for d in range(1, n):
            R[d] = H @ W
            W = loop.M @ W
        weight = (n - lags)[:, None, None] * np.where(lags == 0, 1.0, 2.0)[:, None, None] / n**2  # +-d folded
        R_t, c_t = R.transpose(0, 2, 1), c.transpose(0, 2, 1)
        folded = np.where(lags[:, None, None] == 0, 2 * R**2 + 4 * R * c, R**2 + R_t**2 + 2 * (R * c + R_t * c_t))
        cov_terms = np.sum(weight * folded, axis=0)
        B = np.array([[1.0 if t in signals.mean_square_terms((s,)) else 0.0 for t in terms] for s in m.scores])
        ms = B @ np.array([complete(self.plant, loop.mean_squares())[t] for t in terms])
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

    def curves(self, theta: tuple[float, ...], omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """ln Y of each pair (n_pairs, n) and the gap signals' PSDs (n_gap_signals, n) at `omega`, interpolated
        between the ticks around theta's delay as `predict` is."""
        d, fraction = self._bracket(theta[2])
        (y0, p0), (y1, p1) = (self.responses(self._at_ticks(theta, k)[1], omega, omega) for k in (d, d + 1))
        step = y1 - y0
        step.imag = wrap(step.imag)
        return y0 + fraction * step, p0 * (p1 / p0) ** fraction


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
    ci: tuple[float, float]
    fixed: bool
    at_bound: bool


@dataclass(frozen=True)
class OcmFit:
    """The fitted parameters, the fit's chi-square, and the measurement beside the fitted prediction."""

    task_title: str
    measurement: Measurement
    parameters: tuple[FittedParameter, ...]
    theta: tuple[float, ...]          # every parameter, held ones included, in `OcmRunModel.parameters` order
    fitted: np.ndarray                # f(theta) at the estimate
    residuals: np.ndarray             # (m - f) / se; nan where unused (`Measurement.used`)
    covariance: np.ndarray            # of the measurement's used entries, as fitted
    raised: dict[str, float]          # scores whose standard error the OCM's window statistics raised, by how much
    chi2: float
    dof: float                        # nu = E[chi2] under the error model
    scale: float                      # max(1, chi2 / nu): the covariance's inflation
    solves: int
    evaluations: int
    wall_s: float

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
    with threadpool_limits(1, user_api="blas"):  # its products are small: a second thread only adds contention
        return _fit(task, measurement, fix)


def _fit(task: Task, measurement: Measurement, fix: tuple[str, ...]) -> tuple[OcmFit, OcmRunModel]:
    t0 = time.perf_counter()
    model = OcmRunModel(task, measurement)
    unknown = [f for f in fix if f not in model.names]
    if unknown:
        raise ConfigError(f"cannot hold {', '.join(map(repr, unknown))}: the parameters are {', '.join(model.names)}")
    free = [i for i, name in enumerate(model.names) if name not in fix]
    if not free:
        raise ConfigError("every parameter is held: nothing to fit")
    nominal = np.array([p.nominal for p in model.parameters])
    lower = np.array([p.bounds[0] for p in model.parameters])
    upper = np.array([p.bounds[1] for p in model.parameters])
    used = measurement.used
    m, phases = measurement.values[used], measurement.phase_rows[used]
    scores = np.zeros(used.size, bool)
    scores[measurement.blocks["scores"]] = True
    scores = scores[used]
    evaluations = [0]

    def full(x: np.ndarray) -> tuple[float, ...]:
        theta = nominal.copy()
        theta[free] = x
        return tuple(theta.tolist())

    def residuals(x: np.ndarray, se: np.ndarray) -> np.ndarray:
        evaluations[0] += 1
        r = m - model.predict(full(x))[used]
        r[phases] = wrap(r[phases])
        return r / se

    def jacobian(x: np.ndarray, se: np.ndarray) -> np.ndarray:
        """-df/dtheta / se: the delay's from the interpolation, the others by forward differences at the tick
        nearest the delay (between ticks the derivatives change by O(dt))."""
        theta = full(x)
        tick = int(round(theta[2] / task.dt_s))
        f0 = model.at_ticks(theta, tick)
        columns = []
        for i in free:
            if model.names[i] == "delay_s":
                columns.append(model.delay_slope(theta))
                continue
            step = DB_STEP if model.parameters[i].unit == "dB" else ATTENTION_STEP
            step = step if theta[i] + step <= upper[i] else -step
            moved = list(theta)
            moved[i] += step
            d = model.at_ticks(tuple(moved), tick) - f0
            d[measurement.phase_rows] = wrap(d[measurement.phase_rows])
            columns.append(d / step)
        return -np.stack(columns, axis=1)[used] / se[:, None]

    scales = np.array([{"dB": 10.0, "s": 0.05}.get(model.parameters[i].unit, 0.1) for i in free])

    def least_squares(x0: np.ndarray, se: np.ndarray):
        return optimize.least_squares(residuals, x0, jac=jacobian, bounds=(lower[free], upper[free]), x_scale=scales,
                                      xtol=1e-4, ftol=1e-6, gtol=1e-8, args=(se,))

    covariance = measurement.covariance[np.ix_(used, used)]
    result = least_squares(np.clip(nominal[free], lower[free], upper[free]), np.sqrt(np.diag(covariance)))
    raised = {}
    if measurement.error_model == "spectrum":
        factor = np.ones(covariance.shape[0])
        factor[scores] = np.sqrt(np.maximum(np.diag(model.score_covariance(full(result.x)))
                                            / np.diag(covariance)[scores], 1))
        raised = {s: float(f) for s, f in zip(measurement.scores, factor[scores]) if f > 1}
        if raised:
            covariance = covariance * np.outer(factor, factor)
            result = least_squares(result.x, np.sqrt(np.diag(covariance)))
    se = np.sqrt(np.diag(covariance))
    theta = full(result.x)
    r = residuals(result.x, se)
    J = jacobian(result.x, se)
    corr = covariance / np.outer(se, se)
    A_inv = np.linalg.pinv(J.T @ J)
    cov = A_inv @ J.T @ corr @ J @ A_inv
    dof = float(np.trace(corr) - np.trace(J @ A_inv @ J.T @ corr))
    chi2 = float(r @ r)
    scale = max(1.0, chi2 / dof)
    t = stdtrit(max(dof, 1.0), 0.5 + LEVEL / 2)
    fitted = []
    j = 0
    for i, p in enumerate(model.parameters):
        if i not in free:
            fitted.append(FittedParameter(p.name, p.unit, p.nominal, p.nominal, float("nan"), (p.nominal, p.nominal),
                                          True, False))
            continue
        sd = float(np.sqrt(cov[j, j] * scale))
        fitted.append(FittedParameter(p.name, p.unit, p.nominal, theta[i], sd, (theta[i] - t * sd, theta[i] + t * sd),
                                      False, bool(result.active_mask[j] != 0)))
        j += 1
    residual = np.full(used.size, np.nan)
    residual[used] = r
    out = OcmFit(task.title, measurement, tuple(fitted), theta, model.predict(theta), residual, covariance, raised, chi2,
                 dof, scale, model.solves, evaluations[0], time.perf_counter() - t0)
    return out, model
