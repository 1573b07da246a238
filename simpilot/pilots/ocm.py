"""The OCM pilot in the loop: the solved model (`ocm_solver`) realised at the loop rate.

Per tick k (dt, delay tau = d dt exactly):

1. perception: the display sample y[k] plus observation noise v[k] ~ N(0, V_y / dt) enters a
   d-tick buffer; the pilot perceives y_p[k] = y[k-d] + v[k-d] (zero before t = tau);
2. prediction and gain: u_c[k] = -Lbar (e^{A1 tau} p[k] + q[k]), where the predictor integral
   q(t) = int_{t-tau}^t e^{A1 (t-s)} B1 u_c(s) ds is, for commands held over each tick, exactly
   q[k] = sum_{i=1..d} e^{A1 (i-1) dt} Gam u_c[k-i] (Gam = int_0^dt e^{A1 s} ds B1): a d-tap FIR;
3. output: the motor-lag state u[k], held over the tick;
4. updates, each exact for inputs held over the tick:
   filter  p' = (A1 - K C1) p + B1 u_c(t - tau) + K y_p  ->  p[k+1] = Phi_f p + G_f [u_c[k-d]; y_p[k]],
   motor   T_N u' + u = u_c + v_u, v_u[k] ~ N(0, V_u / dt)  ->  u[k+1] = Phi_m u + G_m (u_c[k] + v_u[k]).

The internal model assumes the vehicle sees the continuous motor output; the loop holds u[k]
over each tick. That and the held, sampled noises are the only departures from the
continuous-time OCM; `discrete_covariance` gives the exact statistics of this discrete loop.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from ..errors import ConfigError
from ..noise import NoiseStream
from ..statespace import noise_covariance, whole_ticks, zoh
from ..task import Task
from .ocm_solver import OcmSolution, read_parameters, solve


class OcmPilot:
    name = "ocm"

    def __init__(self, solution: OcmSolution, dt: float, controls: tuple[str, ...]):
        s = solution
        self.solution = s
        self.displays = tuple(d.name for d in s.params.displays)
        self.d = whole_ticks(s.params.delay_s, dt, "OCM delay", minimum=1)
        self.dt = dt
        if tuple(s.params.controls) != tuple(controls):
            raise ConfigError("OCM controls must be the task's controls in the same order")
        n1, m = s.A1.shape[0], s.T_N.shape[0]
        ny = s.C1.shape[0]
        Mt = scipy.linalg.expm(s.A1 * s.params.delay_s)
        filt = zoh(s.A1 - s.K @ s.C1, np.hstack([s.B1, s.K]), dt)
        pred = zoh(s.A1, s.B1, dt)
        motor = zoh(-np.linalg.inv(s.T_N), np.linalg.inv(s.T_N), dt)
        self._gain_p = (s.L @ Mt).T.copy()  # u_c = -(p @ gain_p + history @ fir)
        taps, F = [], pred.G_late
        for _ in range(self.d):  # taps for u_c[k-1], u_c[k-2], ..., u_c[k-d]
            taps.append((s.L @ F).T)
            F = pred.Phi @ F
        self._fir = np.vstack(taps[::-1])  # rows follow the history, oldest command first
        self._PhiF = filt.Phi.T.copy()
        self._Gf_u = filt.G_late[:, :m].T.copy()
        self._Gf_y = filt.G_late[:, m:].T.copy()
        self._PhiM = motor.Phi.T.copy()
        self._GmT = motor.G_late.T.copy()
        self._obs_sd = np.sqrt(np.diag(s.V_y) / dt)
        self._motor_sd = np.sqrt(np.diag(s.V_u) / dt)
        self._noise_sd = np.concatenate([self._obs_sd, self._motor_sd])
        self.n1, self.m, self.ny = n1, m, ny
        self._noise = None
        # the command history is a ring of d slots (u_c[k] overwrites u_c[k-d] in slot k mod d);
        # instead of shifting it, the FIR taps are rotated: fir_ring[j] applies when u_c[k] goes to slot j
        d = self.d
        self._fir_ring = np.zeros((d, d * m, m))
        for j in range(d):
            for age in range(1, d + 1):  # u_c[k-age] sits in slot (j - age) mod d
                slot = (j - age) % d
                self._fir_ring[j, slot * m:(slot + 1) * m] = self._fir[(d - age) * m:(d - age + 1) * m]

    @classmethod
    def from_task(cls, task: Task, variant: str | None = None) -> "OcmPilot":
        return cls(solve(task.aircraft.model, read_parameters(task, variant)), task.dt_s, task.controls)

    def reset(self, rng: np.random.Generator, n_replicas: int) -> None:
        if self._noise is not None:
            self._noise.close()
        self._noise = NoiseStream(rng, (n_replicas, self.ny + self.m))
        self.p = np.zeros((n_replicas, self.n1))
        self.u = np.zeros((n_replicas, self.m))
        self._seen = np.zeros((self.d + 1, n_replicas, self.ny))  # y + v, ring buffer
        self._ring = np.zeros((n_replicas, self.d * self.m))  # u_c of the last d ticks
        self._k = 0

    def close(self) -> None:
        """Stop the noise worker (the loop calls this when a run ends)."""
        if self._noise is not None:
            self._noise.close()

    def step(self, displays: np.ndarray) -> np.ndarray:
        k, d, m = self._k, self.d, self.m
        noise = self._noise.next() * self._noise_sd
        self._seen[k % (d + 1)] = displays + noise[:, : self.ny]
        y_p = self._seen[(k - d) % (d + 1)]  # slots not yet written hold zeros
        slot = slice((k % d) * m, (k % d + 1) * m)
        u_c_late = self._ring[:, slot]  # u_c[k-d]
        u_c = -(self.p @ self._gain_p + self._ring @ self._fir_ring[k % d])
        out = self.u
        self.p = self.p @ self._PhiF + u_c_late @ self._Gf_u + y_p @ self._Gf_y
        self.u = self.u @ self._PhiM + (u_c + noise[:, self.ny:]) @ self._GmT
        self._ring[:, slot] = u_c
        self._k += 1
        return out


def _blocks(sizes: dict[str, int]) -> tuple[dict[str, slice], int]:
    """Consecutive slices of the given sizes, and the total size."""
    out, o = {}, 0
    for key, size in sizes.items():
        out[key] = slice(o, o + size)
        o += size
    return out, o


def discrete_loop(task: Task, pilot: OcmPilot) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray], slice, slice]:
    """The simulated loop (vehicle ZOH, exact filtered-noise disturbance, this pilot) as one
    discrete linear system s[k+1] = M s[k] + N n[k], n ~ N(0, I); returns (M, N, H, xd, wd) with
    H[name] the row giving each output and control at tick k from s[k], xd the disturbance
    states in s and wd the disturbance noise in n.

    s = [x_v, x_d, p, u, u_prev, perceived y+v at k-1..k-d, u_c at k-1..k-d]."""
    mdl = task.aircraft.model
    iv, idist = task.vehicle_index, task.disturbance_index
    veh = zoh(mdl.A[np.ix_(iv, iv)], mdl.B[iv], task.dt_s)
    filt = task.shaping_filter
    W = np.array([[filt.intensity]])
    Phi_d = scipy.linalg.expm(filt.A * task.dt_s)
    L_d = np.linalg.cholesky(noise_covariance(filt.A, filt.E, W, task.dt_s))
    disp = mdl.output_index(list(pilot.displays))
    nv, nd, n1, m, ny, d = len(iv), len(idist), pilot.n1, pilot.m, pilot.ny, pilot.d
    offs, ns = _blocks({"xv": nv, "xd": nd, "p": n1, "u": m, "up": m, "seen": ny * d, "cmd": m * d})
    noff, nn = _blocks({"dist": nd, "vy": ny, "vu": m})
    M, N = np.zeros((ns, ns)), np.zeros((ns, nn))
    seen_last = slice(offs["seen"].start + ny * (d - 1), offs["seen"].stop)
    cmd_last = slice(offs["cmd"].start + m * (d - 1), offs["cmd"].stop)
    # u_c = -(Lp p + FIR over the command register); register block i holds u_c[k-1-i]
    Uc = np.zeros((m, ns))
    Uc[:, offs["p"]] = -pilot._gain_p.T
    for i in range(d):
        b = offs["cmd"].start + m * i
        j = d - 1 - i  # the pilot's history is oldest first
        Uc[:, b:b + m] = -pilot._fir[j * m:(j + 1) * m].T
    # vehicle and disturbance
    M[offs["xv"], offs["xv"]] = veh.Phi
    M[offs["xv"], offs["u"]] = veh.G_late
    M[offs["xd"], offs["xd"]] = Phi_d
    N[offs["xd"], noff["dist"]] = L_d
    # filter: p' = PhiF p + Gf_u u_c[k-d] + Gf_y y_p[k]
    M[offs["p"], offs["p"]] = pilot._PhiF.T
    M[offs["p"], cmd_last] = pilot._Gf_u.T
    M[offs["p"], seen_last] = pilot._Gf_y.T
    # motor: u' = PhiM u + Gm (u_c + v_u)
    Gm = pilot._GmT.T
    M[offs["u"], offs["u"]] = pilot._PhiM.T
    M[offs["u"]] += Gm @ Uc
    N[offs["u"], noff["vu"]] = Gm * pilot._motor_sd
    M[offs["up"], offs["u"]] = np.eye(m)
    # perception register: newest slot = y[k] + v[k], y[k] = C_v x_v + C_d x_d + D u_prev
    first = slice(offs["seen"].start, offs["seen"].start + ny)
    M[first, offs["xv"]] = mdl.C[np.ix_(disp, iv)]
    M[first, offs["xd"]] = mdl.C[np.ix_(disp, idist)]
    M[first, offs["up"]] = mdl.D[disp]
    N[first, noff["vy"]] = np.diag(pilot._obs_sd)
    for i in range(1, d):
        a = offs["seen"].start + ny * i
        M[a:a + ny, a - ny:a] = np.eye(ny)
        b = offs["cmd"].start + m * i
        M[b:b + m, b - m:b] = np.eye(m)
    M[offs["cmd"].start:offs["cmd"].start + m] = Uc
    H = {}
    for i, name in enumerate(mdl.output_names):
        row = np.zeros(ns)
        row[offs["xv"]] = mdl.C[i, iv]
        row[offs["xd"]] = mdl.C[i, idist]
        row[offs["u"]] = mdl.D[i]
        H[name] = row
    for j, name in enumerate(mdl.input_names):
        row = np.zeros(ns)
        row[offs["u"].start + j] = 1.0
        H[name] = row
    return M, N, H, offs["xd"], noff["dist"]


def discrete_rms(task: Task, pilot: OcmPilot) -> tuple[dict[str, float], float]:
    """Stationary RMS of every output and control of the simulated discrete loop, and the loop's
    slowest decay rate (1/s) for choosing a run-in.

    Filtered-noise reticle: the discrete Lyapunov equation of the whole loop. Sum of sines: the
    pilot's noises by the Lyapunov equation with the reticle noise off, plus, per sine, the
    steady-state response to the reticle states x_d[k] = Im(g e^{j omega k dt}) as an exogenous
    input (whole periods: the sines' powers add)."""
    M, N, H, xd, wd = discrete_loop(task, pilot)
    rho = float(np.max(np.abs(np.linalg.eigvals(M))))
    if rho >= 1:
        raise ConfigError(f"the discrete OCM loop is unstable (spectral radius {rho:.6f})")
    sines = task.disturbance.kind == "sum_of_sines"
    if sines:
        N = N.copy()
        N[:, wd] = 0.0
    P = scipy.linalg.solve_discrete_lyapunov(M, N @ N.T)
    ms = {name: max(row @ P @ row, 0.0) for name, row in H.items()}
    if sines:
        others = np.setdiff1d(np.arange(M.shape[0]), np.arange(M.shape[0])[xd])
        Moo, Mod = M[np.ix_(others, others)], M[others, xd]
        for w, g in zip(task.sines.omega_rad_s, task.sine_state_amplitudes):
            z = np.exp(1j * w * task.dt_s)
            amp = np.linalg.solve(z * np.eye(len(others)) - Moo, Mod @ g)
            for name, row in H.items():
                ms[name] += abs(row[others] @ amp + row[xd] @ g) ** 2 / 2
    return {name: float(np.sqrt(v)) for name, v in ms.items()}, -np.log(rho) / task.dt_s
