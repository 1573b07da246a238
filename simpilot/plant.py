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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .disturbances.shaping_filter import DisturbanceModel
from .disturbances.sines import SinesDesign
from .errors import ConfigError
from .linear.discrete import DiscreteSystem
from .linear.statespace import StateSpace, zoh
from .signals import SignalMap


@dataclass(frozen=True)
class VehicleModel:
    """x' = A x + B u + B_w w,  y = y0 + C x + D u + D_w w: `system`'s inputs are the controls, then
    the exogenous inputs; y0 the outputs at the operating point."""

    system: StateSpace
    n_controls: int
    operating_point: dict[str, float]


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
        nd, nv = self.n_disturbance, sys.A.shape[0]
        # rows of every source signal over [x_d; x_v] and over u
        rows: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for i, name in enumerate(sys.output_names):
            rows[name] = (np.concatenate([D_w[i] @ C_w, sys.C[i]]), sys.D[i, self._control_cols])
        for i, name in enumerate(d_out):
            rows[name] = (np.concatenate([f.model.C[i], np.zeros(nv)]), np.zeros(len(self.controls)))
        for control in signals.controls:
            feed = np.zeros(len(self.controls))
            if control.name in self.controls:
                feed[self.controls.index(control.name)] = 1.0
            rows[control.name] = (np.zeros(nd + nv), feed)
        self._source_rows = rows
        control_names = {c.name for c in signals.controls}
        # a nonlinear vehicle's outputs that its linear model leaves out (3-D poses) have no row
        self.linear_signals = tuple(s.name for s in signals.signals
                                    if s.name not in control_names and signals.is_linear(s.name)
                                    and all(t in rows for t in signals.linear_terms(s.name)))
        C, D = [], []
        for name in self.linear_signals:
            over_states, over_controls = self._row(name)
            C.append(over_states)
            D.append(over_controls)
        A = np.block([[f.model.A, np.zeros((nd, nv))], [B_w @ C_w, sys.A]])
        B = np.vstack([np.zeros((nd, len(self.controls))), sys.B[:, self._control_cols]])
        E = np.vstack([f.model.E, np.zeros((nv, f.model.E.shape[1]))])
        by_name = {s.name: s for s in signals.signals}
        try:
            self.model = StateSpace(A, B, np.array(C).reshape(-1, nd + nv), np.array(D).reshape(-1, len(self.controls)),
                                    E, f.model.states + sys.states, tuple(by_name[c] for c in self.controls),
                                    tuple(by_name[n] for n in self.linear_signals), f.model.noises)
        except ConfigError as exc:
            raise ConfigError(f"design plant: {exc}") from None
        self.noise_intensity = np.eye(E.shape[1]) * f.intensity
        trim = vehicle.operating_point
        self.operating_point = {n: sum(c * trim.get(s, 0.0) for s, c in signals.linear_terms(n).items())
                                for n in self.linear_signals}
        self._discretised: dict[float, DiscretePlant] = {}

    def _row(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """A linear signal's row over [x_d; x_v] and over u: the sum of its sources' rows."""
        over_states, over_controls = 0.0, 0.0
        for source, coefficient in self.signals.linear_terms(name).items():
            states, controls = self._source_rows[source]
            over_states, over_controls = over_states + coefficient * states, over_controls + coefficient * controls
        return over_states, over_controls

    @property
    def sines(self) -> SinesDesign | None:
        return self.disturbance.sines

    def display_offsets(self, displays) -> np.ndarray | None:
        """The displays' values at the operating point (pilots regulate deviations from it); None when
        they are all zero."""
        y0 = np.array([self.operating_point.get(n, 0.0) for n in displays])
        return y0 if np.any(y0) else None

    def discrete(self, dt: float) -> DiscretePlant:
        if dt in self._discretised:
            return self._discretised[dt]
        sys, f = self.vehicle.system, self.disturbance.filter
        B_w, _, C_w = self._exogenous
        nd = self.n_disturbance
        veh = zoh(sys.A, np.hstack([sys.B[:, self._control_cols], B_w]), dt)
        m = len(self.controls)
        Phi_d, L_d = f.discretised(dt)
        names = self.linear_signals + self.controls
        C = np.vstack([self.model.C, np.zeros((m, self.model.C.shape[1]))])
        D = np.vstack([self.model.D, np.eye(m)])
        out = DiscretePlant(dt, names, veh.Phi, veh.G_late[:, :m], veh.G_late[:, m:] @ C_w, Phi_d, L_d,
                            C[:, nd:], C[:, :nd], D)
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
