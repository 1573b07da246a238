"""The OCM pilot in the loop: the solved model (`solver`) realised at the loop rate.

Per tick k (dt, delay tau = d dt exactly, display i's cue increment (n_i + f_i) dt, 0 <= f_i < 1):

0. sensors (seed 001 Fig 2, where a display has sensor dynamics): y[k] through their exact ZOH
   discretisation, y_s[k] = C_s x_s[k] + D_s y[k], x_s[k+1] = Phi_s x_s[k] + G_s y[k];
1. perception: the display sample y[k] plus observation noise v[k] ~ N(0, V_y / dt) enters a
   delay line; the pilot perceives y_p[k] = y[k-d] + v[k-d] (zero before t = tau), display i
   interpolated between samples for its cue increment, (1 - f_i) s_i[k-d-n_i] + f_i s_i[k-d-n_i-1]
   (s = y + v): a delay here, Pade sections in the model the filter runs on (`solver`);
2. prediction and gain: u_c[k] = -Lbar (e^{A1 tau} p[k] + q[k]), where the predictor integral
   q(t) = int_{t-tau}^t e^{A1 (t-s)} B1 u_c(s) ds is, for commands held over each tick, exactly
   q[k] = sum_{i=1..d} e^{A1 (i-1) dt} Gam u_c[k-i] (Gam = int_0^dt e^{A1 s} ds B1): a d-tap FIR;
3. output: the motor-lag state u[k], held over the tick;
4. updates, each exact for inputs held over the tick:
   filter  p' = (A1 - K C1) p + B1 u_c(t - tau) + K y_p  ->  p[k+1] = Phi_f p + G_f [u_c[k-d]; y_p[k]],
   motor   T_N u' + u = u_c + v_u, v_u[k] ~ N(0, V_u / dt)  ->  u[k+1] = Phi_m u + G_m (u_c[k] + v_u[k]).

The internal model assumes the vehicle sees the continuous motor output; the loop holds u[k]
over each tick. That and the held, sampled noises are the only departures from the
continuous-time OCM; `discrete_system` is this map exactly, so the loop's own statistics follow.
"""

from __future__ import annotations

import numpy as np

from ...blocks import Needs
from ...closed_loop import OMEGA
from ...decomposition import DisplayUse, Source, SpectralModel
from ...delay import DelayLine
from ...errors import ConfigError
from ...linear.discrete import DiscreteSystem
from ...linear.statespace import realise, whole_ticks, zoh
from ...noise import NoiseSource
from ...plant import DesignPlant
from ...prediction import Prediction, with_exact_loop
from .solver import OcmParameters, OcmSolution, solve


#: what the OCM's prediction is
OCM_MODEL = "OCM covariance solution (its filtered-noise model of the disturbance)"


class OcmPilot:
    name = "ocm"
    needs = Needs()

    def __init__(self, solution: OcmSolution, dt: float, display_offsets: np.ndarray | None = None):
        s = solution
        self.solution, self.dt = s, dt
        self.displays = tuple(d.name for d in s.params.displays)
        self.controls = tuple(s.params.controls)
        self.delay_ticks = d = whole_ticks(s.delay_s, dt, "OCM delay (with the common cue delay)", minimum=1)
        ticks = s.cue_increments_s / dt
        whole = np.floor(ticks + 1e-9)
        self._fractions = np.where(ticks - whole > 1e-9, ticks - whole, 0.0)[:, None]  # f_i
        self._increments = whole.astype(int)  # n_i
        self._seen_ticks = d + self._increments  # each display's whole ticks of delay (then f_i of one more)
        self._per_display = bool(s.cue_increments_s.any())  # else every display is perceived d ticks late
        self.display_offsets = np.zeros(len(self.displays)) if display_offsets is None else display_offsets
        self._offsets = None if display_offsets is None else display_offsets[:, None]
        n1, m, ny = s.A1.shape[0], s.T_N.shape[0], s.C1.shape[0]
        self._sizes = (n1, m, ny)
        Mt = s.predictor
        self._filter = zoh(s.A1 - s.K @ s.C1, np.hstack([s.B1, s.K]), dt)
        self._motor = zoh(-np.linalg.inv(s.T_N), np.linalg.inv(s.T_N), dt)
        pred = zoh(s.A1, s.B1, dt)
        self._gain_p = s.L @ Mt  # u_c = -(gain_p p + sum of taps x past commands)
        taps, F = [], pred.G_late
        for _ in range(d):  # taps for u_c[k-1], u_c[k-2], ..., u_c[k-d]
            taps.append(s.L @ F)
            F = pred.Phi @ F
        self._fir = np.hstack(taps[::-1])  # (m, d m), oldest command first
        # the command line is a ring of d slots: instead of shifting it, the taps are rotated with it;
        # taps_by_position[j] applies when the next command goes to slot j (which holds u_c[k-d])
        taps = np.zeros((d, m, d * m))
        for j in range(d):
            for age in range(1, d + 1):  # u_c[k-age] sits in slot (j - age) mod d
                slot = (j - age) % d
                taps[j, :, slot * m:(slot + 1) * m] = -self._fir[:, (d - age) * m:(d - age + 1) * m]
        self._taps_by_position = list(taps)
        # the realisation is signal-major (a row of replicas per state); the noise sample of a tick is
        # (replica, [observation; motor]) and enters through its own matrices
        self._obs_sd = np.sqrt(np.diag(s.V_y) / dt)
        self._motor_sd = np.sqrt(np.diag(s.V_u) / dt)
        # [v_y; G_m v_u] = noise_mix z: the tick's observation noise and its motor noise through the lag
        self._noise_mix = np.block([[np.diag(self._obs_sd), np.zeros((ny, m))],
                                    [np.zeros((m, ny)), self._motor.G_late * self._motor_sd]])
        # [p[k+1]; gain_p p[k+1]] = filter_step [u_c[k-d]; y_p[k]; p[k]] (the gain's part of u_c[k+1] comes
        # with the state), and u[k+1] = motor_step [u; u_c] + G_m v_u
        filter_step = np.hstack([self._filter.G_late, self._filter.Phi])
        self._filter_step = np.vstack([filter_step, self._gain_p @ filter_step])
        self._motor_step = np.hstack([self._motor.Phi, self._motor.G_late])
        self._perceived = DelayLine(int((self._seen_ticks + (self._fractions[:, 0] > 0)).max()))  # y + v
        self._sensors = _sensor_stage(s.params.displays, dt)  # (Phi_s, G_s, C_s, D_s) or None
        self._commands = DelayLine(d - 1)    # u_c of the last d ticks
        self._noise = NoiseSource(ny + m)

    def reset(self, rng: np.random.Generator, n_replicas: int) -> None:
        n1, m, ny = self._sizes
        self._noise.reset(rng, n_replicas)
        self._perceived.reset((ny, n_replicas))
        self._sensed = None if self._sensors is None else np.zeros((self._sensors[0].shape[0], n_replicas))
        self._commands.reset((m, n_replicas))
        self._history = self._commands.history()
        self._noises = np.zeros((ny + m, n_replicas))
        self._observation, self._motor_noise = self._noises[:ny], self._noises[ny:]  # v_y, G_m v_u
        # double-buffered stacks, filter [u_c[k-d]; y_p[k]; p; gain_p p] and motor [u; u_c]; for each
        # parity: (u_c[k-d] rows, y_p rows, filter input, next filter's [p; gain_p p], gain_p p, u_c rows,
        # motor input, next motor's u, this u as (n_replicas, m))
        filters = [np.zeros((m + ny + n1 + m, n_replicas)) for _ in range(2)]
        motors = [np.zeros((2 * m, n_replicas)) for _ in range(2)]
        self._views = [(f[:m], f[m:m + ny], f[:m + ny + n1], g[m + ny:], f[m + ny + n1:], mo[m:], mo, mn[:m], mo[:m].T)
                       for f, g, mo, mn in ((filters[0], filters[1], motors[0], motors[1]),
                                            (filters[1], filters[0], motors[1], motors[0]))]
        self._parity = 0

    def step(self, displays: np.ndarray) -> np.ndarray:
        y = displays.T if self._offsets is None else displays.T - self._offsets
        if self._sensors is not None:
            Phi_s, G_s, C_s, D_s = self._sensors
            y, self._sensed = C_s @ self._sensed + D_s @ y, Phi_s @ self._sensed + G_s @ y
        late, seen, filter_in, filter_out, gain_part, u_c, motor_in, motor_out, out = self._views[self._parity]
        self._parity ^= 1
        commands, perceived = self._commands, self._perceived
        np.dot(self._noise_mix, self._noise.next().T, out=self._noises)  # [v_y; G_m v_u]
        np.add(self._observation, y, out=perceived.next_slot())  # y + v_y
        perceived.commit()
        np.dot(self._taps_by_position[commands.position], self._history, out=u_c)
        u_c -= gain_part  # gain_p p[k]
        late[:] = commands.delayed(self.delay_ticks - 1)  # u_c[k-d]
        if self._per_display:  # y_p[k], display i (1 - f_i) s[k-d-n_i] + f_i s[k-d-n_i-1]
            early, late_s = perceived.delayed_rows(self._seen_ticks), perceived.delayed_rows(self._seen_ticks + 1)
            np.add(early, self._fractions * (late_s - early), out=seen)
        else:
            seen[:] = perceived.delayed(self.delay_ticks)  # y_p[k]
        np.dot(self._filter_step, filter_in, out=filter_out)
        np.dot(self._motor_step, motor_in, out=motor_out)
        motor_out += self._motor_noise
        commands.push(u_c)
        return out  # u[k], held over the tick

    def noises(self, n_ticks: int) -> np.ndarray:
        """The unit noises of its next n_ticks steps, [observation; motor] (`blocks.LinearPilot`)."""
        return self._noise.take(n_ticks)

    def discrete_system(self) -> DiscreteSystem:
        """The exact map [displays; unit noises (observation, then motor)] -> controls that `step` runs.
        State [p, u, sensor states, perceived y + v at k-1..k-D (D the longest display delay), u_c at k-1..k-d]."""
        n1, m, ny = self._sizes
        d, D = self.delay_ticks, self._perceived.depth - 1
        n_s = 0 if self._sensors is None else self._sensors[0].shape[0]
        p, u, x_s = slice(0, n1), slice(n1, n1 + m), slice(n1 + m, n1 + m + n_s)
        top = n1 + m + n_s
        seen = [slice(top + i * ny, top + (i + 1) * ny) for i in range(D)]
        base = top + D * ny
        cmd = [slice(base + i * m, base + (i + 1) * m) for i in range(d)]
        nc = base + d * m
        Uc = np.zeros((m, nc))  # u_c[k] over the state; command block i holds u_c[k-1-i]
        Uc[:, p] = -self._gain_p
        for i in range(d):
            Uc[:, cmd[i]] = -self._fir[:, (d - 1 - i) * m:(d - i) * m]
        Phi, G = np.zeros((nc, nc)), np.zeros((nc, ny + ny + m))
        Phi[p, p] = self._filter.Phi
        Phi[p, cmd[-1]] = self._filter.G_late[:, :m]
        for i, (ticks, f) in enumerate(zip(self._seen_ticks, self._fractions[:, 0])):  # display i `ticks` (+ f) late
            Phi[p, seen[ticks - 1].start + i] += (1 - f) * self._filter.G_late[:, m + i]
            if f:
                Phi[p, seen[ticks].start + i] += f * self._filter.G_late[:, m + i]
        Phi[u, u] = self._motor.Phi
        Phi[u] += self._motor.G_late @ Uc
        G[u, ny + ny:] = self._motor.G_late * self._motor_sd
        if self._sensors is None:
            G[seen[0], :ny] = np.eye(ny)
        else:
            Phi_s, G_s, C_s, D_s = self._sensors
            G[seen[0], :ny], Phi[seen[0], x_s], Phi[x_s, x_s], G[x_s, :ny] = D_s, C_s, Phi_s, G_s
        G[seen[0], ny:ny + ny] = np.diag(self._obs_sd)
        Phi[cmd[0]] = Uc
        for i in range(1, D):
            Phi[seen[i], seen[i - 1]] = np.eye(ny)
        for i in range(1, d):
            Phi[cmd[i], cmd[i - 1]] = np.eye(m)
        C = np.zeros((m, nc))
        C[:, u] = np.eye(m)
        return DiscreteSystem(Phi, G, C, np.zeros((m, ny + ny + m)), noise_inputs=ny + m)

    def describing_function(self, omega: np.ndarray) -> np.ndarray:
        """Y_p(j omega): displays -> controls, (n_omega, n_controls, n_displays) (`solver.OcmSolution`)."""
        return self.solution.describing_function(omega)

    def predict(self, plant: DesignPlant) -> Prediction:
        ms = {k: v**2 for k, v in self.solution.output_rms().items()}
        return with_exact_loop(plant, self, OCM_MODEL, ms)

    def spectral_model(self, plant: DesignPlant) -> SpectralModel:
        """The covariance solution's parts (`decomposition`): its describing function, the observation noise on
        each display as perceived, Y_p,perceived[:, i] sqrt(V_y,i), and the motor noise on each control,
        (T_N s + I)^-1[:, j] sqrt(V_u,j); with each display's threshold gain, noise and innovations' share."""
        sol = self.solution
        Yp, motor = sol.describing_function(OMEGA, perceived=True), sol.motor_response(OMEGA)
        sources = [Source(f"observation noise, {d}", Yp[:, :, i] * np.sqrt(sol.V_y[i, i]))
                   for i, d in enumerate(self.displays)]
        sources += [Source(f"motor noise, {c}", motor[:, :, j] * np.sqrt(sol.V_u[j, j]))
                    for j, c in enumerate(self.controls)]
        shares = sol.command_shares()
        use = tuple(DisplayUse(d, float(sol.threshold_gains[i]), float(sol.V_y[i, i]),
                               dict(zip(self.controls, map(float, shares[i])))) for i, d in enumerate(self.displays))
        return SpectralModel(OCM_MODEL, self.displays, sol.describing_function, tuple(sources), True, use)

    def parameters(self) -> dict:
        s = self.solution
        out = {"delay_s": s.delay_s, "motor_time_constants_s": np.diag(s.T_N).tolist(),
               "observation_noise_V_y": dict(zip(self.displays, np.diag(s.V_y).tolist())),
               "motor_noise_V_u": dict(zip(self.controls, np.diag(s.V_u).tolist())), "iterations": s.iterations}
        if s.cue_increments_s.any():  # the cue delays beyond the common one (in delay_s)
            out["cue_delay_increments_s"] = dict(zip(self.displays, s.cue_increments_s.tolist()))
        return out

    def close(self) -> None:
        self._noise.close()


def _sensor_stage(displays, dt: float):
    """(Phi_s, G_s, C_s, D_s): every display's sensor dynamics side by side, discretised exactly for a display held
    over the tick (a display without one passes through); None when no display has any."""
    if all(d.sensor is None for d in displays):
        return None
    parts = [realise(*d.sensor) if d.sensor is not None else None for d in displays]
    n_s = sum(f[0].shape[0] for f in parts if f is not None)
    ny = len(displays)
    A, B, C, D = np.zeros((n_s, n_s)), np.zeros((n_s, ny)), np.zeros((ny, n_s)), np.eye(ny)
    at = 0
    for i, f in enumerate(parts):
        if f is None:
            continue
        A_f, B_f, C_f, D_f = f
        q = A_f.shape[0]
        A[at:at + q, at:at + q], B[at:at + q, i], C[i, at:at + q], D[i, i] = A_f, B_f[:, 0], C_f[0], D_f[0, 0]
        at += q
    step = zoh(A, B, dt)
    return step.Phi, step.G_late, C, D


def design(plant: DesignPlant, params: OcmParameters, dt: float) -> OcmPilot:
    """Solve the OCM on the design plant and realise it at dt."""
    if tuple(params.controls) != plant.controls:
        raise ConfigError(f"OCM controls {list(params.controls)} must be the task's controls {list(plant.controls)}, "
                          "in order")
    solution = solve(plant.model, plant.noise_intensity, params, tick_s=dt)
    return OcmPilot(solution, dt, plant.display_offsets([d.name for d in params.displays]))
