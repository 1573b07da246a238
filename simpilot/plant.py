"""The design plant: the linear model pilots are designed on, never the object that is flown.

A vehicle gives its linear model about its operating point (`VehicleModel`), a disturbance the
shaping filter a pilot models it by (`DisturbanceModel`), and the task's signal map says how the
displays and scores are formed from them. `DesignPlant` composes the three (seed 000 Fig C.3 is
this composition for the F-14):

    x = [x_d; x_v],   x_d' = A_d x_d + E_d w,   x_v' = A_v x_v + B_v u + B_w C_d x_d,
    every linear signal s = C_s x + D_s u  (vehicle outputs, disturbance outputs, linear derived),

w white with intensity W, u the task's controls (the vehicle's other inputs held at trim), the
vehicle's exogenous inputs driven by the disturbance outputs of the same name. `discrete(dt)` is
the plant the loop runs: the vehicle's exact ZOH with u and the disturbance outputs held over each
tick, and the filter discretised exactly.

**Transport delay** (`VehicleModel.input_delay_s` = tau, seed 002's W_c e^{-j omega tau}): the vehicle
responds to z(t) = u(t - tau). `model` (the OCM's) carries it as a cascade of first-order Pade sections
(1 - s tau/2n) / (1 + s tau/2n), n = ceil(tau / PADE_SECTION_S); `discrete(dt)` exactly, as a register of
the last tau / dt controls; `frequency_model` exactly, as e^{-j omega tau}.

**Predicted outputs** (`VehicleModel.predicted`): for a vehicle output y, the display of a predictor
that knows the vehicle's linear model, y_pred = y + C x_e + D (u - z) with x_e' = (A - I / T_w) x_e + B (u - z):
the output as it will be once the controls already given have acted (seed 002's "math model of controlled
element" ahead of the delay), named y + PREDICTED_SUFFIX. The washout T_w (PREDICTOR_WASHOUT_S) keeps the
predictor from integrating its model's errors for ever, as a real one must; it also keeps a vehicle with
free integrators (K/s) from giving the model a redundant, marginally stable mode (x_e integrates u - z,
whose mean is zero). Its cost: the prediction of an integrator's output errs by about tau / T_w of that
output, 1.5 % at tau = 1.5 s. The lead form (`VehicleModel.lead`): y + T_pr y',
from the output and its rate output, named y + LEAD_SUFFIX (seed 002's predictor "K_c (1 + s T_pr)").

**Forcing** (`VehicleModel.forcing`): what the vehicle does that its linear model leaves out and that is known
exactly, as sinusoids (or constants) on its state equations: a nonlinear aircraft's rotating earth in its turn.
Predictions add its exact steady-state response through the pilot's loop
(`closed_loop.FrequencyLoop.forcing_mean_squares`); a linear vehicle flying the model applies it exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.linalg

from .disturbances.shaping_filter import DisturbanceModel
from .disturbances.sines import SinesDesign
from .errors import ConfigError
from .linear.discrete import DiscreteSystem
from .linear.resolvent import Resolvent
from .linear.statespace import StateSpace, whole_ticks, zoh
from .signals import Signal, SignalMap


#: the longest delay one Pade section of the continuous model stands for (s): its phase is within 2.1 % of the
#: delay's up to 5 rad/s
PADE_SECTION_S = 0.1
#: the predictor's washout time constant (s; module docstring)
PREDICTOR_WASHOUT_S = 100.0
#: the name of an output's predicted twin: OUTPUT + this
PREDICTED_SUFFIX = "_predicted"
#: the name of an output's lead-form twin: OUTPUT + this
LEAD_SUFFIX = "_lead"


@dataclass(frozen=True)
class Forcing:
    """A deterministic forcing of the vehicle's states that its linear model leaves out and that is known exactly
    (the rotating earth's Coriolis force in a turn): x' = A x + B z + Re[amplitude e^{j omega t}] (omega = 0: a
    constant, amplitude real)."""

    name: str
    omega_rad_s: float
    amplitude: np.ndarray  # (n_vehicle_states,), complex

    def mean_square(self, response: np.ndarray) -> np.ndarray:
        """The steady-state mean square of a response of complex amplitude `response`: |y|^2 / 2 (y^2 at omega = 0)."""
        return np.abs(response) ** 2 * (1.0 if self.omega_rad_s == 0 else 0.5)

    def tick_columns(self, A: np.ndarray, dt: float) -> np.ndarray:
        """(n, 2): the forcing's exact integral over tick k is cos(w k dt) G[:, 0] + sin(w k dt) G[:, 1], with
        Gam = int_0^dt e^{A (dt - s)} e^{j w s} ds amplitude (the augmented exponential), G = [Re Gam, -Im Gam]."""
        n = A.shape[0]
        M = np.zeros((n + 1, n + 1), complex)
        M[:n, :n], M[:n, n], M[n, n] = A, self.amplitude, 1j * self.omega_rad_s
        gam = scipy.linalg.expm(M * dt)[:n, n]
        return np.stack([gam.real, -gam.imag], axis=1)


@dataclass(frozen=True)
class VehicleModel:
    """x' = A x + B z + B_w w,  y = y0 + C x + D z + D_w w with z(t) = u(t - input_delay_s): `system`'s inputs
    are the controls, then the exogenous inputs; y0 the outputs at the operating point; `predicted` the
    outputs with a predicted twin (module docstring)."""

    system: StateSpace
    n_controls: int
    operating_point: dict[str, float]
    input_delay_s: float = 0.0
    predicted: tuple[str, ...] = ()
    lead: tuple[tuple[str, str], ...] = ()  # (output, its rate output) with a lead-form twin
    lead_s: float = 0.0                     # T_pr of the lead form
    forcing: tuple[Forcing, ...] = ()       # what the linear model leaves out, known exactly


def pade_cascade(tau: float, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C, D) of n first-order Pade sections (1 - s a) / (1 + s a), a = tau / 2n, in series on each of m
    channels: z = C x + D u approximates u(t - tau)."""
    n = max(1, int(np.ceil(tau / PADE_SECTION_S - 1e-9)))
    a = tau / (2 * n)
    # one section: x' = (-x + u) / a, y = 2 x - u (so y/u = (2 - (1 + s a)) / (1 + s a))
    A1, B1, C1, D1 = np.zeros((n, n)), np.zeros((n, 1)), np.zeros((1, n)), np.array([[(-1.0) ** n]])
    for i in range(n):  # section i takes y_{i-1} = sum_j c_j x_j + (-1)^i u
        A1[i, i] = -1 / a
        prev_C = C1[0].copy()
        A1[i] += prev_C / a
        B1[i, 0] = (-1.0) ** i / a
        C1[0] = 2 * np.eye(n)[i] - prev_C
    return np.kron(np.eye(m), A1), np.kron(np.eye(m), B1), np.kron(np.eye(m), C1), np.kron(np.eye(m), D1)


@dataclass(frozen=True)
class DiscretePlant:
    """The plant of the loop at dt, every linear signal and control as rows:

        x_v[k+1] = Phi_v x_v + G_u u[k] + G_d x_d[k],   x_d[k+1] = Phi_d x_d + L_d n[k],  n ~ N(0, I),
        s[k] = C_v x_v + C_d x_d + D_u u,

    u held over [t_k, t_k+1), the disturbance outputs C x_d[k] held too; L_d L_d' is the exact
    covariance of the filter's state increment over one tick."""

    dt_s: float
    names: tuple[str, ...]
    Phi_v: np.ndarray
    G_u: np.ndarray
    G_d: np.ndarray
    Phi_d: np.ndarray
    L_d: np.ndarray
    C_v: np.ndarray
    C_d: np.ndarray
    D_u: np.ndarray

    def rows(self, names) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        idx = [self.names.index(n) for n in names]
        return self.C_v[idx], self.C_d[idx], self.D_u[idx]


@dataclass(frozen=True)
class FrequencyModel:
    """The plant for frequency responses, the delay exact: states [x_v; x_e] (no filter, no Pade), and every
    linear signal s = C_v x + C_d x_d + D_u u + D_z z with x' = A x + A_d x_d + B_u u + B_z z, z = e^{-s tau} u."""

    A: np.ndarray
    A_d: np.ndarray
    B_u: np.ndarray
    B_z: np.ndarray
    C_v: np.ndarray
    C_d: np.ndarray
    D_u: np.ndarray
    D_z: np.ndarray
    delay_s: float

    @cached_property
    def resolvent(self) -> Resolvent:
        """(j omega I - A)^-1 at any frequencies, A's Schur form computed once (`linear.resolvent`)."""
        return Resolvent(self.A)


@dataclass(frozen=True)
class _Row:
    """A signal's row over the filter states x_d, the vehicle states x_v, the predictor's x_e, the controls u
    and the delayed controls z (z is u when there is no delay)."""

    d: np.ndarray
    v: np.ndarray
    e: np.ndarray
    u: np.ndarray
    z: np.ndarray

    def __add__(self, other: "_Row") -> "_Row":
        return _Row(self.d + other.d, self.v + other.v, self.e + other.e, self.u + other.u, self.z + other.z)

    def __rmul__(self, c: float) -> "_Row":
        return _Row(c * self.d, c * self.v, c * self.e, c * self.u, c * self.z)


class DesignPlant:
    """The vehicle's linear model driven by the disturbance's filter, with every linear signal as an output."""

    def __init__(self, vehicle: VehicleModel, disturbance: DisturbanceModel, signals: SignalMap,
                 controls: tuple[str, ...]):
        self.vehicle, self.disturbance, self.signals = vehicle, disturbance, signals
        self.controls = tuple(controls)
        sys, f = vehicle.system, disturbance.filter
        self.n_disturbance = f.model.A.shape[0]
        vehicle_inputs = sys.input_names
        bad = [c for c in self.controls if c not in vehicle_inputs[:vehicle.n_controls]]
        if bad:
            raise ConfigError(f"controls {bad} are not inputs of the vehicle; it has: "
                              f"{', '.join(vehicle_inputs[:vehicle.n_controls])}")
        self._control_cols = [vehicle_inputs.index(c) for c in self.controls]
        exogenous = vehicle_inputs[vehicle.n_controls:]
        d_out = f.model.output_names
        missing = [w for w in exogenous if w not in d_out]
        if missing:
            raise ConfigError(f"the vehicle's exogenous inputs {missing} are not outputs of the disturbance "
                              f"(it gives {', '.join(d_out)})")
        C_w = f.model.C[[d_out.index(w) for w in exogenous]]  # exogenous inputs over x_d
        B_w, D_w = sys.B[:, vehicle.n_controls:], sys.D[:, vehicle.n_controls:]
        self._exogenous = (B_w, D_w, C_w)
        nd, nv, m = self.n_disturbance, sys.A.shape[0], len(self.controls)
        unknown = [n for n in vehicle.predicted + tuple(x for pair in vehicle.lead for x in pair)
                   if n not in sys.output_names]
        if unknown:
            raise ConfigError(f"predicted (or lead-form) outputs {unknown} are not outputs of the vehicle")
        self.delay_s = float(vehicle.input_delay_s)
        ne = nv if vehicle.predicted and self.delay_s > 0 else 0  # with no delay a prediction is the output
        B_u, D_u = sys.B[:, self._control_cols], sys.D[:, self._control_cols]
        zero_e, zero_u = np.zeros(ne), np.zeros(m)
        rows: dict[str, _Row] = {}
        for i, name in enumerate(sys.output_names):
            rows[name] = _Row(D_w[i] @ C_w, sys.C[i].copy(), zero_e, zero_u, D_u[i].copy())
        for name in vehicle.predicted:  # y + C x_e + D (u - z)
            i = sys.output_names.index(name)
            y = rows[name]
            rows[name + PREDICTED_SUFFIX] = _Row(y.d, y.v, sys.C[i].copy() if ne else zero_e, D_u[i].copy(), y.z - D_u[i])
        for name, rate in vehicle.lead:  # y + T_pr y'
            rows[name + LEAD_SUFFIX] = rows[name] + vehicle.lead_s * rows[rate]
        for i, name in enumerate(d_out):
            rows[name] = _Row(f.model.C[i].copy(), np.zeros(nv), zero_e, zero_u, zero_u)
        for control in signals.controls:
            feed = np.zeros(m)
            if control.name in self.controls:
                feed[self.controls.index(control.name)] = 1.0
            rows[control.name] = _Row(np.zeros(nd), np.zeros(nv), zero_e, feed, zero_u)
        self._source_rows = rows
        control_names = {c.name for c in signals.controls}
        # a nonlinear vehicle's outputs that its linear model leaves out (3-D poses) have no row
        self.linear_signals = tuple(s.name for s in signals.signals
                                    if s.name not in control_names and signals.is_linear(s.name)
                                    and all(t in rows for t in signals.linear_terms(s.name)))
        self._rows = [self._row(name) for name in self.linear_signals]
        # the frequency-domain plant: [x_v; x_e], z exact
        pred = np.eye(ne) if ne else np.zeros((0, nv))  # x_e rows over a vehicle-sized block
        A_e = pred @ (sys.A - np.eye(nv) / PREDICTOR_WASHOUT_S) @ pred.T
        A_fx = np.block([[sys.A, np.zeros((nv, ne))], [np.zeros((ne, nv)), A_e]])
        self.frequency_model = FrequencyModel(
            A_fx, np.vstack([B_w @ C_w, np.zeros((ne, nd))]), np.vstack([np.zeros((nv, m)), pred @ B_u]),
            np.vstack([B_u, -pred @ B_u]), self._stack("v", "e"), self._stack("d"), self._stack("u"),
            self._stack("z"), self.delay_s)
        # the continuous model: [x_d; x_v; x_p (Pade); x_e]
        if self.delay_s > 0:
            A_p, B_p, C_p, D_p = pade_cascade(self.delay_s, m)
        else:
            A_p, B_p, C_p, D_p = np.zeros((0, 0)), np.zeros((0, m)), np.zeros((m, 0)), np.eye(m)
        n_p = A_p.shape[0]
        Z = np.zeros
        A = np.block([
            [f.model.A, Z((nd, nv)), Z((nd, n_p)), Z((nd, ne))],
            [B_w @ C_w, sys.A, B_u @ C_p, Z((nv, ne))],
            [Z((n_p, nd)), Z((n_p, nv)), A_p, Z((n_p, ne))],
            [Z((ne, nd)), Z((ne, nv)), -pred @ B_u @ C_p, A_e]])
        B = np.vstack([Z((nd, m)), B_u @ D_p, B_p, pred @ (B_u - B_u @ D_p)])
        E = np.vstack([f.model.E, Z((nv + n_p + ne, f.model.E.shape[1]))])
        fm = self.frequency_model
        C = np.hstack([fm.C_d, fm.C_v[:, :nv], fm.D_z @ C_p, fm.C_v[:, nv:]])
        D = fm.D_u + fm.D_z @ D_p
        by_name = {s.name: s for s in signals.signals}
        delay_states = tuple(Signal(f"{c}_delay_{k}", by_name[c].unit) for c in self.controls
                             for k in range(n_p // m if m else 0))
        predictor_states = tuple(Signal(f"{x.name}{PREDICTED_SUFFIX}", x.unit) for x in sys.states) if ne else ()
        try:
            self.model = StateSpace(A, B, C.reshape(-1, A.shape[0]), D.reshape(-1, m), E,
                                    f.model.states + sys.states + delay_states + predictor_states,
                                    tuple(by_name[c] for c in self.controls),
                                    tuple(by_name[n] for n in self.linear_signals), f.model.noises)
        except ConfigError as exc:
            raise ConfigError(f"design plant: {exc}") from None
        self.noise_intensity = np.eye(E.shape[1]) * f.intensity
        trim = vehicle.operating_point
        twin_of = {n + PREDICTED_SUFFIX: n for n in vehicle.predicted} | {n + LEAD_SUFFIX: n for n, _ in vehicle.lead}
        self.operating_point = {n: sum(c * trim.get(twin_of.get(s, s), 0.0) for s, c in signals.linear_terms(n).items())
                                for n in self.linear_signals}  # a twin's: its output's (a rate is 0 in trim)
        self._discretised: dict[float, DiscretePlant] = {}

    def _stack(self, *parts: str) -> np.ndarray:
        """The linear signals' rows over the given parts of `_Row`, side by side."""
        return np.array([np.concatenate([getattr(r, p) for p in parts]) for r in self._rows]).reshape(len(self._rows), -1)

    def _row(self, name: str) -> _Row:
        """A linear signal's row: the sum of its sources' rows."""
        terms = list(self.signals.linear_terms(name).items())
        out = terms[0][1] * self._source_rows[terms[0][0]]
        for source, coefficient in terms[1:]:
            out = out + coefficient * self._source_rows[source]
        return out

    @property
    def sines(self) -> SinesDesign | None:
        return self.disturbance.sines

    def display_offsets(self, displays) -> np.ndarray | None:
        """The displays' values at the operating point (pilots regulate deviations from it); None when
        they are all zero."""
        y0 = np.array([self.operating_point.get(n, 0.0) for n in displays])
        return y0 if np.any(y0) else None

    def delay_ticks(self, dt: float) -> int:
        return whole_ticks(self.delay_s, dt, "the vehicle's transport delay", minimum=0) if self.delay_s else 0

    def discrete(self, dt: float) -> DiscretePlant:
        """The loop's plant at dt, the delay as a register of the last d = tau / dt controls: state
        [x_v; u[k-1] .. u[k-d]; x_e], z[k] = u[k-d]."""
        if dt in self._discretised:
            return self._discretised[dt]
        sys, f = self.vehicle.system, self.disturbance.filter
        B_w, _, C_w = self._exogenous
        m, nv = len(self.controls), sys.A.shape[0]
        fm = self.frequency_model
        ne = fm.A.shape[0] - nv
        d = self.delay_ticks(dt)
        veh = zoh(sys.A, np.hstack([sys.B[:, self._control_cols], B_w]), dt)
        Phi, G_u, G_w = veh.Phi, veh.G_late[:, :m], veh.G_late[:, m:]
        n = nv + d * m + ne
        Phi_a, G_a, G_d = np.zeros((n, n)), np.zeros((n, m)), np.zeros((n, G_w.shape[1]))
        Phi_a[:nv, :nv], G_d[:nv] = Phi, G_w
        last = slice(nv + (d - 1) * m, nv + d * m)
        e = slice(nv + d * m, n)
        rows_v, rows_e = fm.C_v[:, :nv], fm.C_v[:, nv:]
        C_v = np.zeros((len(self.linear_signals), n))
        C_v[:, :nv], C_v[:, e] = rows_v, rows_e
        if d:
            Phi_a[:nv, last] = G_u
            G_a[nv:nv + m] = np.eye(m)
            for k in range(1, d):
                Phi_a[nv + k * m:nv + (k + 1) * m, nv + (k - 1) * m:nv + k * m] = np.eye(m)
            C_v[:, last] = fm.D_z
            D_sig = fm.D_u
        else:
            G_a[:nv] = G_u
            D_sig = fm.D_u + fm.D_z
        if ne:
            pe = zoh(fm.A[nv:, nv:], sys.B[:, self._control_cols], dt)
            Phi_a[e, e], G_a[e] = pe.Phi, pe.G_late
            Phi_a[e, last] = -pe.G_late  # ne > 0 only with a delay: d >= 1
        Phi_d, L_d = f.discretised(dt)
        names = self.linear_signals + self.controls
        C = np.vstack([C_v, np.zeros((m, n))])
        D = np.vstack([D_sig, np.eye(m)])
        C_d = np.vstack([fm.C_d, np.zeros((m, fm.C_d.shape[1]))])
        out = DiscretePlant(dt, names, Phi_a, G_a, G_d @ C_w, Phi_d, L_d, C, C_d, D)
        self._discretised[dt] = out
        return out
    def control_to(self, displays, controls, dt: float) -> DiscreteSystem:
        """The exact discrete map `controls` -> `displays` of the vehicle (disturbance left out, other
        controls held at zero)."""
        p = self.discrete(dt)
        C_v, _, D_u = p.rows(displays)
        cols = [self.controls.index(c) for c in controls]
        if np.any(D_u[:, cols]):
            raise ConfigError("a display has feedthrough from a control")
        return DiscreteSystem(p.Phi_v, p.G_u[:, cols], C_v, np.zeros((len(displays), len(cols))))
