"""Steady-state Optimal Control Model of the pilot (Kleinman, Baron & Levison 1970; seed 000
Sec. 2, seed 001 Sec. II): the mathematics.

System x' = A x + B u + E w (w white, intensity W), displays y = C x + D u.

* Control: cost J = sum q_i y_i^2 + sum r_j u_j^2 + sum g_j u_j'^2. With chi = [x; u] and
  u' as the control, the LQR gives u' = -G^-1 (P21 x + P22 u), i.e.
  T_N u' + u = u_c = -L* x with T_N = P22^-1 G and L* = P22^-1 P21; the rate weights g_j are
  root-found so that diag T_N equals the required motor time constants.
* Motor: T_N u' + u = u_c + v_u, v_u white with V_u,j = pi rho_m sigma_uj^2 (or sigma_ucj^2 of the
  commanded control, or limit_j^2 of the control's limit: `Conventions.motor_noise_variance`).
* Cue delays (seed 001 Sec. II): display i is generated d_i late (simulator cueing). The common part
  d_0 (min d_i, or its whole ticks of the loop's dt when a loop realises the model) joins the pilot's
  delay, tau = tau_pilot + d_0, exactly; each increment d_i - d_0 is a first-order Pade section
  (1 - s a)/(1 + s a), a = (d_i - d_0)/2 (sections of <= 0.1 s, `plant.pade_cascade`) augmenting the
  system, "Pade approximations ... for different incremental delays in various cue generation paths".
  The perceived display is that section's output.
* Sensory dynamics (seed 001 Fig 2, optional): a display's `sensor` transfer function (the vestibular
  canals' or otoliths') filters it before the delays, its states augmenting the system as well.
* Perception: y_p(t) = y(t - tau) + v_y(t - tau), V_y,i = pi (rho_0 / f_i) sigma_yi^2 / N_i^2 (the pi
  factor per `Conventions.observation_noise_factor`),
  N_i = erfc(a_i / (sqrt 2 sigma_yi)) (threshold describing function, seed 001 eq. 2.6-2.8);
  f_i is the attention fraction within the display's modality (no sharing across modalities).
* Estimation: Kalman filter for chi(t - tau) on the augmented system
  chi' = A1 chi + B1 u_c + E1 [w; v_u], A1 = [[A, B], [0, -T_N^-1]], B1 = [0; T_N^-1],
  E1 = blkdiag(E, T_N^-1), y = C1 chi, C1 = [C D]; exact predictor
  chi_hat(t) = e^{A1 tau} p(t) + int_{t-tau}^t e^{A1 (t-s)} B1 u_c(s) ds.
* Covariance: X = X_hat + Sigma_p with (A1 - B1 Lbar) X_hat + X_hat (.)' + e^{A1 tau} K V_y K' e^{A1' tau} = 0
  and Sigma_p = e^{A1 tau} Sigma e^{A1' tau} + int_0^tau e^{A1 s} E1 W1 E1' e^{A1' s} ds.
* The noise intensities depend on the variances they produce: a fixed point, iterated
  until every intensity changes by < tol: a secant step per log intensity after a first step that takes
  the geometric mean of old and new (a plain damped iteration oscillates where thresholds steepen the map),
  finished by Powell's hybrid root finder when the coupling keeps those steps from settling
  (`SECANT_ITERATIONS`, `SLOW_CHANGE`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg
from scipy import optimize
from scipy.special import erfc

from ...errors import NumericalError
from ...linear.statespace import StateSpace, noise_covariance, realise
from ...plant import pade_cascade
from ...signals import Signal

#: threshold describing functions are floored here so an unused display stays finite
MIN_THRESHOLD_GAIN = 1e-4
#: the noise fixed point's secant steps: the smallest residual slope trusted, the largest step in log intensity
MIN_RESIDUAL_SLOPE, MAX_LOG_STEP = 0.05, 2.0
#: frequencies per batched solve of the describing function
DF_CHUNK = 1024
#: the noise fixed point stops when no log intensity changes by this much: the design is known to about it
FIXED_POINT_TOL = 1e-6
#: the per-intensity secant steps settle a weakly coupled noise fixed point (the F-14's 4 intensities in 17) but
#: converge only linearly on a coupled one (the hover's 16 took 79): still changing by SLOW_CHANGE after
#: SECANT_ITERATIONS, the fixed point is finished by Powell's hybrid method, whose Jacobian then pays for itself
#: (the hover in 37 evaluations)
SECANT_ITERATIONS, SLOW_CHANGE = 12, 1e-3
#: the control solutions of the last designs, by the bytes of their problem (`solve_control`): a fit, or a sweep
#: of the noise ratios, the delay or the attention, poses the same control problem at every design
CONTROL_CACHE_SIZE = 16
#: a Riccati equation near one solved is solved by Newton's steps from that solution (`_newton_care`): they end at the
#: first step changing it by less than this fraction of its largest entry (its error then of the order of the square),
#: in at most NEWTON_STEPS
NEWTON_TOL, NEWTON_STEPS = 1e-9, 8
_CONTROL_CACHE: dict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


class OcmError(NumericalError):
    """The OCM cannot be solved for this plant (the message names the cause)."""


@dataclass(frozen=True)
class Display:
    name: str
    modality: str
    attention: float
    threshold: float
    cue_delay_s: float = 0.0  # the simulator's delay in generating this cue (beyond it, the pilot's own)
    sensor: tuple[tuple[float, ...], tuple[float, ...]] | None = None  # sensory dynamics (num, den in s)

#: the suffixes of a display's twins in the OCM's augmented model: sensed (sensor dynamics), then delayed
SENSED_SUFFIX, CUE_SUFFIX = "@sensed", "@cue"


#: the normalisations of the noise intensities that OCM sources use (docs/guide/pilots.md, "OCM conventions")
OBSERVATION_FACTORS = {"pi": np.pi, "unity": 1.0}
MOTOR_VARIANCES = ("control", "commanded", "limit")


@dataclass(frozen=True)
class Conventions:
    """How the noise ratios are turned into intensities.

    observation_noise_factor: V_y = c rho sigma_y^2 / N^2 with c = pi ("pi": Kleinman, Baron & Levison
    1970; seed 001 eq. 2.5, rho in normalised power per rad/s) or c = 1 ("unity").
    motor_noise_variance: V_u = pi rho_m times the variance of the control u ("control": seed 001
    eq. 2.13), of the commanded control u_c = -L* x_hat ("commanded"), or the square of the control's limit, its
    maximum allowable deviation that the cost coefficient r = 1 / limit^2 is built from ("limit": seed 000
    Table 4.1's limits; a fixed intensity, outside the fixed point)."""

    observation_noise_factor: str = "pi"
    motor_noise_variance: str = "control"

    def __post_init__(self):
        if self.observation_noise_factor not in OBSERVATION_FACTORS:
            raise ValueError(f"observation_noise_factor {self.observation_noise_factor!r}")
        if self.motor_noise_variance not in MOTOR_VARIANCES:
            raise ValueError(f"motor_noise_variance {self.motor_noise_variance!r}")


@dataclass(frozen=True)
class OcmParameters:
    displays: tuple[Display, ...]
    output_weights: dict[str, float]  # q_i on outputs (1 / limit^2)
    controls: tuple[str, ...]
    control_weights: tuple[float, ...]  # r_j (1 / limit^2)
    motor_time_constants_s: tuple[float, ...]
    delay_s: float
    observation_noise_ratio: float  # rho_0, full attention
    motor_noise_ratio: float  # rho_m
    conventions: Conventions = Conventions()

    def replace(self, **changes) -> "OcmParameters":
        return replace(self, **changes)


def db_to_ratio(db: float) -> float:
    return 10.0 ** (db / 10.0)


@dataclass(frozen=True)
class OcmSolution:
    """Everything the time-domain pilot and the predictions need."""

    params: OcmParameters
    model: StateSpace
    A1: np.ndarray
    B1: np.ndarray
    C1: np.ndarray  # displays over chi
    predictor: np.ndarray  # e^{A1 tau}
    L: np.ndarray  # Lbar: u_c = -L chi_hat (zero on the u part)
    T_N: np.ndarray
    rate_weights: np.ndarray
    K: np.ndarray  # filter gain
    V_y: np.ndarray  # observation-noise intensities (diagonal)
    V_u: np.ndarray  # motor-noise intensities (diagonal)
    X: np.ndarray  # covariance of chi
    threshold_gains: np.ndarray
    iterations: int  # evaluations of the noise fixed-point map (iterations, then any root-finder calls)
    delay_s: float  # tau: the pilot's delay plus the displays' common cue delay
    cue_increments_s: np.ndarray  # each display's cue delay beyond the common one (Pade in the model)

    @property
    def n_x(self) -> int:
        return self.model.A.shape[0]

    def output_rms(self) -> dict[str, float]:
        """Predicted RMS of every model output, state and control."""
        m = self.model
        C_all = np.hstack([m.C, m.D])
        out = dict(zip(m.output_names, np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", C_all, self.X, C_all), 0))))
        out.update(zip(m.state_names, np.sqrt(np.diag(self.X)[: self.n_x])))
        out = {k: v for k, v in out.items() if CUE_SUFFIX not in k and SENSED_SUFFIX not in k}  # the model's own
        out.update(zip(m.input_names, np.sqrt(np.diag(self.X)[self.n_x:])))
        return out

    def cost(self) -> float:
        """J = sum q sigma_y^2 + sum r sigma_u^2 (control-rate part excluded)."""
        rms = self.output_rms()
        j = sum(q * rms[n] ** 2 for n, q in self.params.output_weights.items())
        return j + sum(r * rms[n] ** 2 for n, r in zip(self.params.controls, self.params.control_weights))

    def describing_function(self, omega_rad_s: np.ndarray, perceived: bool = False) -> np.ndarray:
        """Y_p(j omega): displays -> controls (n_omega, n_u, n_y), delays (the cue increments exact) and sensor
        dynamics included (`perceived`: from the displays as perceived, after their sensors and cue delays).

        From the filter, predictor and gain: u_c = H_c(s) e^{-s tau} y_cue, with
        (I + Lbar [e^{A1 tau} F B1 e^{-s tau} + (sI - A1)^-1 (I - e^{A1 tau} e^{-s tau}) B1]) u_c
        = -Lbar e^{A1 tau} F K y_p, F = (sI - A1 + K C1)^-1, then u = (T_N s + I)^-1 u_c."""
        w = np.atleast_1d(np.asarray(omega_rad_s, float))
        n, nu = self.A1.shape[0], self.T_N.shape[0]
        I_n, Mt, L = np.eye(n), self.predictor, self.L
        A_f = self.A1 - self.K @ self.C1
        rhs = np.hstack([self.B1, self.K])
        MB = Mt @ self.B1
        out = np.empty((len(w), nu, self.C1.shape[0]), complex)
        for at in range(0, len(w), DF_CHUNK):  # batched solves, a chunk of frequencies at a time
            s = 1j * w[at:at + DF_CHUNK, None, None]
            dl = np.exp(-s * self.delay_s)
            FBK = np.linalg.solve(s * I_n - A_f, np.broadcast_to(rhs, (len(s), *rhs.shape)))
            FB, FK = FBK[:, :, :nu], FBK[:, :, nu:]
            G = np.linalg.solve(s * I_n - self.A1, self.B1 - MB * dl)
            lhs = np.eye(nu) + L @ (Mt @ FB * dl + G)
            Hc = np.linalg.solve(lhs, -(L @ Mt) @ FK)
            out[at:at + DF_CHUNK] = np.linalg.solve(self.T_N * s + np.eye(nu), Hc) * dl
        return out if perceived else out * self._display_paths(np.atleast_1d(omega_rad_s))

    def _display_paths(self, omega_rad_s: np.ndarray) -> np.ndarray:
        """(n_omega, 1, n_y): each display's path to its perception, its sensor's transfer function (1 without
        one) times its exact cue delay beyond the common one."""
        s = 1j * omega_rad_s[:, None]
        out = np.exp(-s * self.cue_increments_s[None, :]).astype(complex)
        for i, d in enumerate(self.params.displays):
            if d.sensor is not None:
                out[:, i] *= np.polyval(d.sensor[0], s[:, 0]) / np.polyval(d.sensor[1], s[:, 0])
        return out[:, None, :]

    def motor_response(self, omega_rad_s: np.ndarray) -> np.ndarray:
        """(T_N j omega + I)^-1: the motor lag from a commanded control (or the motor noise) to the control,
        (n_omega, n_u, n_u)."""
        s = 1j * np.atleast_1d(np.asarray(omega_rad_s, float))[:, None, None]
        return np.linalg.inv(self.T_N * s + np.eye(self.T_N.shape[0]))

    def remnant_spectrum(self, omega_rad_s: np.ndarray) -> np.ndarray:
        """Open-loop control remnant: two-sided PSD matrix of u from v_y and v_u (n_omega, n_u, n_u)."""
        Y = self.describing_function(omega_rad_s, perceived=True)  # the observation noise enters as perceived
        motor = self.motor_response(omega_rad_s)
        herm = lambda a: np.conj(np.swapaxes(a, 1, 2))  # noqa: E731
        return Y @ self.V_y @ herm(Y) + motor @ self.V_u @ herm(motor)

    def command_shares(self) -> np.ndarray:
        """(n_displays, n_u): the share of each commanded control's variance diag(Lbar X_hat Lbar') that each
        display's innovations drive. The filter's innovations are white with intensity V_y (diagonal: independent
        display by display), so X_hat = sum_i X_hat_i with
        (A1 - B1 Lbar) X_hat_i + X_hat_i (.)' + e^{A1 tau} K_i V_y,i K_i' e^{A1' tau} = 0."""
        Acl = self.A1 - self.B1 @ self.L
        parts = []
        for i in range(self.C1.shape[0]):
            drive = self.V_y[i, i] * np.outer(self.predictor @ self.K[:, i], self.predictor @ self.K[:, i])
            X_i = scipy.linalg.solve_continuous_lyapunov(Acl, -drive)
            parts.append(np.diag(self.L @ X_i @ self.L.T))
        parts = np.array(parts)
        return parts / np.maximum(parts.sum(axis=0), 1e-300)

def _filtered_output(model: StateSpace, output: str, name: str, filt: tuple) -> StateSpace:
    """`model` with a SISO filter (A_f, B_f, C_f, D_f) driven by its output `output`, the filter's output added
    as output `name` and its states appended (named NAME0, NAME1, ...)."""
    A_f, B_f, C_f, D_f = (np.atleast_2d(np.asarray(x, float)) for x in filt)
    k = model.output_index([output])[0]
    n, q = model.A.shape[0], A_f.shape[0]
    c, d = model.C[k:k + 1], model.D[k:k + 1]
    A = np.block([[model.A, np.zeros((n, q))], [B_f @ c, A_f]])
    B = np.vstack([model.B, B_f @ d])
    E = np.vstack([model.E, np.zeros((q, model.E.shape[1]))])
    C = np.vstack([np.hstack([model.C, np.zeros((model.C.shape[0], q))]), np.hstack([D_f @ c, C_f])])
    D = np.vstack([model.D, D_f @ d])
    unit = model.outputs[k].unit
    return StateSpace(A, B, C, D, E, model.states + tuple(Signal(f"{name}{j}", unit) for j in range(q)), model.inputs,
                      model.outputs + (Signal(name, unit),), model.noises)


def perceived_model(model: StateSpace, displays: tuple[Display, ...], tick_s: float | None = None
                    ) -> tuple[StateSpace, list[str], float, np.ndarray]:
    """(model with each display's sensor dynamics, then a Pade section for each cue delay beyond the common one;
    the names of the displays as perceived; the common cue delay d_0; each display's increment) (module
    docstring); with `tick_s`, d_0 is the whole ticks of the least cue delay."""
    delays = np.array([d.cue_delay_s for d in displays])
    d0 = float(delays.min()) if len(delays) else 0.0
    if tick_s:
        d0 = float(np.floor(d0 / tick_s + 1e-9) * tick_s)
    inc = np.where(delays - d0 > 1e-12, delays - d0, 0.0)
    perceived = [d.name for d in displays]
    for i, d in enumerate(displays):
        if d.sensor is not None:
            model = _filtered_output(model, perceived[i], d.name + SENSED_SUFFIX, realise(*d.sensor))
            perceived[i] = d.name + SENSED_SUFFIX
        if inc[i]:
            A_p, B_p, C_p, D_p = pade_cascade(inc[i], 1)
            model = _filtered_output(model, perceived[i], d.name + CUE_SUFFIX, (A_p, B_p, C_p, D_p))
            perceived[i] = d.name + CUE_SUFFIX
    return model, perceived, d0, inc


def _augment(model: StateSpace, T_N: np.ndarray, display_idx: list[int]):
    n, m = model.B.shape
    Tinv = np.linalg.inv(T_N)
    A1 = np.block([[model.A, model.B], [np.zeros((m, n)), -Tinv]])
    B1 = np.vstack([np.zeros((n, m)), Tinv])
    E1 = np.block([[model.E, np.zeros((n, m))], [np.zeros((m, model.E.shape[1])), Tinv]])
    C1 = np.hstack([model.C[display_idx], model.D[display_idx]])
    return A1, B1, E1, C1


def _care(a, b, q, r, what: str, near: np.ndarray | None = None) -> np.ndarray:
    """The stabilising solution of a' P + P a - P b r^-1 b' P + q = 0: from `near` (the solution of a nearby equation:
    the fixed point's, the rate weights' last) by `_newton_care`, else (or when that does not settle) by scipy."""
    if near is not None and (P := _newton_care(a, b, q, r, near)) is not None:
        return P
    try:
        P = scipy.linalg.solve_continuous_are(a, b, q, r)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise OcmError(f"{what} Riccati equation has no stabilising solution ({exc}): "
                       f"the system is not {'stabilisable' if what == 'control' else 'detectable'} "
                       "from the given controls/displays") from None
    if not np.all(np.isfinite(P)):
        raise OcmError(f"{what} Riccati equation gave a non-finite solution")
    return P


def _newton_care(a, b, q, r, start: np.ndarray) -> np.ndarray | None:
    """Newton-Kleinman's iteration for a' P + P a - P b r^-1 b' P + q = 0 from `start`: with S = b r^-1 b',
    a_k = a - S P_k, solve a_k' P_k+1 + P_k+1 a_k = -(q + P_k S P_k) (scipy's Lyapunov solver). It converges
    quadratically from a stabilising start, so the first step changing P by less than NEWTON_TOL of its largest entry
    leaves it at rounding; None when NEWTON_STEPS do not get there or P does not stabilise a - S P."""
    S = b @ np.linalg.solve(r, b.T)
    P = start
    with np.errstate(all="ignore"):
        for _ in range(NEWTON_STEPS):
            try:
                step = scipy.linalg.solve_continuous_lyapunov((a - S @ P).T, -(q + P @ S @ P))
            except (np.linalg.LinAlgError, ValueError):
                return None
            step = 0.5 * (step + step.T)
            if not np.all(np.isfinite(step)):
                return None
            change, P = np.max(np.abs(step - P)), step
            if change <= NEWTON_TOL * np.max(np.abs(P)):
                return P if np.max(np.linalg.eigvals(a - S @ P).real) < 0 else None
    return None


def solve_control(model: StateSpace, params: OcmParameters) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(L*, T_N, g): LQR on [x; u] with rate weights g tuned so that diag T_N = targets (remembered for the last
    CONTROL_CACHE_SIZE problems: the arrays returned are read-only)."""
    n, m = model.B.shape
    ci = model.input_index(list(params.controls))
    if ci != list(range(m)):
        raise OcmError("the OCM needs every vehicle input as a control, in the vehicle's order")
    names = list(params.output_weights)
    Cq = np.hstack([model.C[model.output_index(names)], model.D[model.output_index(names)]])
    Qbar = Cq.T @ np.diag([params.output_weights[k] for k in names]) @ Cq
    Qbar[n:, n:] += np.diag(params.control_weights)
    A_aug = np.block([[model.A, model.B], [np.zeros((m, n + m))]])
    B_aug = np.vstack([np.zeros((n, m)), np.eye(m)])
    target = np.array(params.motor_time_constants_s, float)
    key = (A_aug.shape, A_aug.tobytes(), Qbar.tobytes(), np.asarray(params.control_weights, float).tobytes(),
           target.tobytes())
    if key not in _CONTROL_CACHE:
        while len(_CONTROL_CACHE) >= CONTROL_CACHE_SIZE:
            del _CONTROL_CACHE[next(iter(_CONTROL_CACHE))]
        solved = _rate_weights(A_aug, B_aug, Qbar, n, params.control_weights, target)
        for array in solved:
            array.setflags(write=False)
        _CONTROL_CACHE[key] = solved
    return _CONTROL_CACHE[key]


def _rate_weights(A_aug: np.ndarray, B_aug: np.ndarray, Qbar: np.ndarray, n: int, control_weights, target: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`solve_control`'s (L*, T_N, g) for the augmented system, by root-finding the rate weights (each Riccati
    equation solved from the last one's solution)."""
    last: list[np.ndarray] = []

    def lqr(log_g):
        G = np.diag(np.exp(log_g))
        P = _care(A_aug, B_aug, Qbar, G, "control", last[0] if last else None)
        last[:] = [P]
        P22, P21 = P[n:, n:], P[n:, :n]
        return np.linalg.solve(P22, G), np.linalg.solve(P22, P21)

    def residual(log_g):
        T_N, _ = lqr(log_g)
        return np.log(np.diag(T_N)) - np.log(target)

    # T_N ~ sqrt(g / q_eff): start from g = r T^2 and let the root finder correct it
    x0 = np.log(np.array(control_weights) * target**2)
    sol = optimize.least_squares(residual, x0, xtol=1e-12, ftol=1e-12, gtol=1e-12)
    if not sol.success or np.max(np.abs(sol.fun)) > 1e-6:
        raise OcmError(f"motor time constants {target.tolist()} s cannot be reached by the rate weights "
                       f"(residual {np.max(np.abs(sol.fun)):.2e})")
    T_N, L_star = lqr(sol.x)
    return L_star, T_N, np.exp(sol.x)


def solve(model: StateSpace, W: np.ndarray, params: OcmParameters, *, tol: float = FIXED_POINT_TOL,
          max_iter: int = 200, damping: float = 0.5, tick_s: float | None = None,
          start: tuple[np.ndarray, np.ndarray] | None = None) -> OcmSolution:
    """Solve the steady-state OCM for the system `model` driven by white noise of intensity W
    (its E columns); raises OcmError naming the cause when it cannot. `tick_s`: the dt of the loop that
    will realise it (the common cue delay is then whole ticks, `perceived_model`). `start`: the (V_y, V_u)
    diagonals the noise fixed point starts from (default: V_y at the full-attention ratio, V_u small), to look
    for another branch of it."""
    if not params.displays:
        raise OcmError("the OCM needs at least one display")
    if max_iter < 1:
        raise ValueError(f"max_iter must be at least 1, got {max_iter}")
    disp_names = [d.name for d in params.displays]
    for name in list(params.output_weights) + disp_names:
        if name not in model.output_names:
            raise OcmError(f"OCM display or cost variable {name!r} is not an output of the design plant")
    model, disp_names, cue_delay_s, increments = perceived_model(model, params.displays, tick_s)
    n, m = model.B.shape
    L_star, T_N, g = solve_control(model, params)
    didx = model.output_index(disp_names)
    A1, B1, E1, C1 = _augment(model, T_N, didx)
    Lbar = np.hstack([L_star, np.zeros((m, m))])
    Acl = A1 - B1 @ Lbar
    if np.max(np.linalg.eigvals(Acl).real) >= 0:
        raise OcmError("the optimal control loop is not stable")
    tau = params.delay_s + cue_delay_s
    Mt = scipy.linalg.expm(A1 * tau)
    W = np.atleast_2d(W)
    conv = params.conventions
    rho = np.array([OBSERVATION_FACTORS[conv.observation_noise_factor] * params.observation_noise_ratio / d.attention
                    for d in params.displays])
    thresholds = np.array([d.threshold for d in params.displays])

    # the predictor's noise integral is linear in W1 = blkdiag(W, V_u): its disturbance part and each motor
    # channel's part once, the fixed point's iterations only weighting them
    k = W.shape[0]
    Q_w = noise_covariance(A1, E1[:, :k], W, tau)
    Q_u = np.array([noise_covariance(A1, E1[:, k + j:k + j + 1], np.eye(1), tau) for j in range(m)])

    last: list[np.ndarray] = []  # the filter's last Riccati solution, where the next is solved from

    def covariance(V_y, V_u):
        W1 = scipy.linalg.block_diag(W, V_u)
        Sigma = _care(A1.T, C1.T, E1 @ W1 @ E1.T, V_y, "filter", last[0] if last else None)
        last[:] = [Sigma]
        K = Sigma @ C1.T @ np.linalg.inv(V_y)
        drive = Mt @ K @ V_y @ K.T @ Mt.T
        X_hat = scipy.linalg.solve_continuous_lyapunov(Acl, -0.5 * (drive + drive.T))
        Sigma_p = Mt @ Sigma @ Mt.T + Q_w + np.einsum("j,jab->ab", np.diag(V_u), Q_u)
        X = X_hat + Sigma_p
        return 0.5 * (X + X.T), K, X_hat

    def intensities(X, X_hat):
        var_y = np.maximum(np.einsum("ij,jk,ik->i", C1, X, C1), 1e-300)
        sigma = np.sqrt(var_y)
        N = np.where(thresholds > 0, erfc(thresholds / (np.sqrt(2) * sigma)), 1.0)
        N = np.maximum(N, MIN_THRESHOLD_GAIN)
        V_y = np.diag(rho * var_y / N**2)
        var_u = {"control": lambda: np.diag(X)[n:], "commanded": lambda: np.diag(Lbar @ X_hat @ Lbar.T),
                 "limit": lambda: 1.0 / np.asarray(params.control_weights)}[conv.motor_noise_variance]()
        V_u = np.diag(np.pi * params.motor_noise_ratio * np.maximum(var_u, 1e-300))
        return V_y, V_u, N

    def update(log_v):
        """log intensities -> the log intensities the resulting loop asks for."""
        V_y, V_u = np.diag(np.exp(log_v[:len(didx)])), np.diag(np.exp(log_v[len(didx):]))
        X, _, X_hat = covariance(V_y, V_u)
        if not np.all(np.isfinite(X)):
            raise OcmError("non-finite covariance in the noise fixed point")
        V_y_new, V_u_new, _ = intensities(X, X_hat)
        return np.log(np.concatenate([np.diag(V_y_new), np.diag(V_u_new)]))

    # start: observation noise at the full-attention ratio, motor noise small.  Each log intensity z_i takes a
    # secant step on its own residual r_i = update(z)_i - z_i (the coupling between intensities is weak, the
    # thresholds make each map steep enough for a plain damped iteration to oscillate); the first step is damped.
    if start is None:
        start = (np.full(len(didx), OBSERVATION_FACTORS[conv.observation_noise_factor] * params.observation_noise_ratio),
                 np.full(m, np.pi * params.motor_noise_ratio * 1e-2))
    log_v = np.log(np.concatenate([np.asarray(start[0], float), np.asarray(start[1], float)]))
    if log_v.shape != (len(didx) + m,) or not np.all(np.isfinite(log_v)):
        raise ValueError(f"start must give {len(didx)} positive observation- and {m} motor-noise intensities")
    change, prev, best = float("nan"), None, (np.inf, log_v)
    settled = False
    for it in range(1, max_iter + 1):
        r = update(log_v) - log_v
        change = float(np.max(np.abs(r)))
        if change < tol:
            log_v, settled = log_v + r, True
            break
        best = min(best, (change, log_v), key=lambda b: b[0])
        if it >= SECANT_ITERATIONS and change > SLOW_CHANGE:
            break
        step = damping * r
        if prev is not None:
            dz, dr = log_v - prev[0], r - prev[1]
            moved = np.abs(dz) > 1e-12
            slope = np.where(moved, dr / np.where(moved, dz, 1.0), -1.0 / damping)  # r'(z_i); unmoved: damped
            slope = np.where(np.abs(slope) < MIN_RESIDUAL_SLOPE, np.copysign(MIN_RESIDUAL_SLOPE, slope), slope)
            step = np.clip(-r / slope, -MAX_LOG_STEP, MAX_LOG_STEP)
        prev = (log_v, r)
        log_v = log_v + step
    if not settled:  # the coupling kept the per-intensity steps from settling: Powell's hybrid method from the best
        # iterate
        root = optimize.root(lambda z: update(z) - z, best[1], method="hybr", options={"xtol": tol * 1e-2})
        if root.success:
            mapped = update(root.x)
            change = float(np.max(np.abs(mapped - root.x)))
        if not root.success or change >= tol:
            raise OcmError(f"noise fixed point did not converge in {it} iterations and {root.nfev} of Powell's method "
                           f"(last relative change {change:.2e})")
        log_v, it = mapped, it + root.nfev
    V_y, V_u = np.diag(np.exp(log_v[:len(didx)])), np.diag(np.exp(log_v[len(didx):]))
    X, K, X_hat = covariance(V_y, V_u)
    _, _, N = intensities(X, X_hat)
    return OcmSolution(params, model, A1, B1, C1, Mt, Lbar, T_N, g, K, V_y, V_u, X, N, it, tau, increments)


def optimal_attention(model: StateSpace, W: np.ndarray, params: OcmParameters, groups: dict[str, list[str]],
                      shares: dict[str, float] | None = None) -> tuple[dict[str, float], OcmSolution]:
    """Visual attention split over `groups` (group -> display names) minimising the cost J.

    A display gets its group's fraction times its share (default 1: the error and its rate read off one
    indicator share its fraction). The fractions are a softmax of free parameters, so they stay positive
    and sum to 1. A split at which the OCM has no solution counts as infinitely costly."""
    names = list(groups)
    shares = shares or {}

    def with_fractions(f):
        lookup = {d: f[i] * shares.get(d, 1.0) for i, g in enumerate(names) for d in groups[g]}
        displays = tuple(replace(d, attention=lookup.get(d.name, d.attention)) for d in params.displays)
        return params.replace(displays=displays)

    def fractions(z):
        e = np.exp(np.concatenate([[0.0], np.atleast_1d(z)]))
        return e / e.sum()

    def cost(z):
        try:
            return solve(model, W, with_fractions(fractions(z))).cost()
        except OcmError:  # a split with no noise fixed point (far from the optimum) is not a candidate
            return np.inf

    if len(names) == 2:
        res = optimize.minimize_scalar(cost, bounds=(-5, 5), method="bounded", options={"xatol": 1e-4})
        z = np.array([res.x])
    else:
        z = optimize.minimize(cost, np.zeros(len(names) - 1), method="Nelder-Mead").x
    f = fractions(z)
    return dict(zip(names, f)), solve(model, W, with_fractions(f))
