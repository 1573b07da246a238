"""The pilot-vehicle loop as a linear system: its exact discrete statistics, and its frequency-domain
statistics in continuous time.

**Exact discrete loop** (`discrete_loop`): the design plant at the loop rate (`DesignPlant.discrete`,
`loop_plant`) closed by a linear pilot's `discrete_system()` (`linear.discrete.feedback`), tick by tick
as the loop runs it:

    y[k]      = displays of (x_v[k], x_d[k], u[k-1])   (feedthrough sees the control held since the last tick)
    u[k]      = C_c x_c[k] + D_c [y[k]; n_p[k]]        (n_p: the pilot's unit white noises)
    x_c[k+1]  = Phi_c x_c[k] + G_c [y[k]; n_p[k]]
    x_v[k+1]  = Phi_v x_v[k] + G_u u[k] + G_d x_d[k]
    x_d[k+1]  = Phi_d x_d[k] + L_d n_d[k]               (filtered noise; under a sum of sines x_d[k] is exogenous)

as s[k+1] = M s[k] + N n[k] + B_e x_d[k], signal[k] = H s[k] + J n[k] + J_e x_d[k]. Stationary mean
squares: P = M P M' + N N' for the noises (`linear.discrete.stationary_covariance`, which gives M's spectral
radius too), plus, per sine x_d[k] = Im(g e^{j w k dt}), the steady-state response (whole periods: the sines'
powers add). Only states reachable from the inputs and observed by a signal through the nonzero pattern of M are
kept: the others stay exactly zero from the zero start, or feed no kept state and no signal (the tail of a delay
line that only a longer-delayed display reads), so the kept states' statistics are the whole loop's.

**Frequency-domain loop** (`FrequencyLoop`): u = Y(jw) e + n, e = P_ed x_d + P_eu u (the pilot's
displays), every signal s = P_sd x_d + P_su u, with n a remnant injected at the controls:
per unit x_d, T_d = P_sd + P_su S Y P_ed; per unit n, T_n = P_su S; S = (I - Y P_eu)^-1. Mean squares
(1/pi) int_0^inf of the two-sided spectra on a log grid, or the sum over the sines.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Callable, Sequence

import numpy as np

from .linear.discrete import DiscreteSystem, feedback, spectral_radius, stationary_covariance
from .plant import DesignPlant, Forcing

#: frequency grid of the continuous-time integrals (rad/s): a remnant falling as w^-2 beyond its
#: neuromuscular corner is negligible past 1e4 rad/s; below 1e-4 rad/s a spectrum flat at S(0) leaves
#: out S(0) 1e-4 / pi of the variance (2e-4 of the F-14 reticle's)
OMEGA = np.logspace(-4, 4, 40001)
#: frequencies of OMEGA per block of its transfers
GRID_BLOCK = 2000
#: a constant forcing's response is taken here (rad/s): a vehicle's free integrators make w = 0 singular, and
#: the loop's slowest mode (> 1e-3 rad/s where a run can settle) is far above it
FORCING_DC_RAD_S = 1e-7


@dataclass(frozen=True)
class DiscreteLoop:
    """s[k+1] = M s[k] + N n[k] + B_e x_d[k],  signal[k] = H s[k] + J n[k] + J_e x_d[k], n ~ N(0, I)."""

    dt_s: float
    names: tuple[str, ...]
    M: np.ndarray
    N: np.ndarray
    B_e: np.ndarray
    H: np.ndarray
    J: np.ndarray
    J_e: np.ndarray
    sines_omega: np.ndarray | None = None  # the forcing sines, with their x_d amplitudes g (one per row)
    sine_amplitudes: np.ndarray | None = None

    def spectral_radius(self) -> float:
        """max |eig M| (`linear.discrete.spectral_radius`)."""
        return spectral_radius(self.M)

    @cached_property
    def _stationary(self) -> tuple[np.ndarray, float]:
        """(P, rho): the stationary state covariance P = M P M' + N N' and M's spectral radius, computed together
        (`linear.discrete.stationary_covariance`)."""
        return stationary_covariance(self.M, self.N @ self.N.T) if self.M.size else (self.M, 0.0)

    def slowest_decay_per_s(self) -> float:
        """-ln(spectral radius) / dt: the decay rate of the loop's slowest mode that the noises reach and a signal
        sees (the radius that the stationary covariance's sum gives, `_stationary`)."""
        rho = self._stationary[1]
        return float("inf") if rho == 0 else float(-np.log(rho) / self.dt_s)

    def mean_squares(self) -> dict[str, float]:
        """Stationary E[signal^2]: the noises by the discrete Lyapunov equation, plus each sine's
        steady-state response to x_d[k] = Im(g e^{j w k dt})."""
        P = self._stationary[0]
        ms = np.einsum("ij,jk,ik->i", self.H, P, self.H) + np.einsum("ij,ij->i", self.J, self.J)
        ms = np.maximum(ms, 0.0)
        if self.sines_omega is not None:
            eye = np.eye(self.M.shape[0])
            for w, g in zip(self.sines_omega, self.sine_amplitudes):
                z = np.exp(1j * w * self.dt_s)
                s = np.linalg.solve(z * eye - self.M, self.B_e @ g) if self.M.size else np.zeros(0)
                ms = ms + np.abs(self.H @ s + self.J_e @ g) ** 2 / 2
        return dict(zip(self.names, map(float, ms)))


def loop_plant(plant: DesignPlant, displays: Sequence[str], dt: float) -> DiscreteSystem:
    """The plant as the loop sees it at dt: inputs [u; e], outputs [displays; every signal and control].

    State [x_v; x_d; u_prev]: x_d only under the filtered noise (e = the filter's unit noises; under a
    sum of sines e = x_d itself, exogenous), u_prev only when a display has feedthrough (it sees the
    control held since the last tick, so the displays never depend on u[k] and the loop is well posed)."""
    p = plant.discrete(dt)
    sines = plant.sines is not None
    shown_v, shown_d, shown_u = p.rows(displays)
    hold = bool(np.any(shown_u))
    nv, nd, m = p.Phi_v.shape[0], p.Phi_d.shape[0], p.G_u.shape[1]
    n_x = nv + (0 if sines else nd) + (m if hold else 0)
    d_rows = slice(nv, nv + (0 if sines else nd))
    held = slice(n_x - (m if hold else 0), n_x)
    Phi, G = np.zeros((n_x, n_x)), np.zeros((n_x, m + nd))
    C = np.zeros((len(displays) + len(p.names), n_x))
    D = np.zeros((C.shape[0], m + nd))
    shown, signal = slice(0, len(displays)), slice(len(displays), C.shape[0])
    Phi[:nv, :nv], G[:nv, :m] = p.Phi_v, p.G_u
    C[shown, :nv], C[signal, :nv], D[signal, :m] = shown_v, p.C_v, p.D_u
    if sines:  # e = x_d: into the vehicle (held) and straight into the signals
        G[:nv, m:], D[shown, m:], D[signal, m:] = p.G_d, shown_d, p.C_d
    else:      # e = the filter's noises
        Phi[:nv, d_rows], Phi[d_rows, d_rows], G[d_rows, m:] = p.G_d, p.Phi_d, p.L_d
        C[shown, d_rows], C[signal, d_rows] = shown_d, p.C_d
    if hold:
        G[held, :m], C[shown, held] = np.eye(m), shown_u
    return DiscreteSystem(Phi, G, C, D, noise_inputs=0 if sines else nd)


def discrete_loop(plant: DesignPlant, displays: Sequence[str], pilot: DiscreteSystem, dt: float) -> DiscreteLoop:
    """The exact discrete loop of `plant` closed by the pilot map [displays; its unit noises] -> controls
    (the plant's controls, in order): `loop_plant` and the pilot closed by `linear.discrete.feedback`."""
    sys = loop_plant(plant, displays, dt)
    m, ny = len(plant.controls), len(displays)
    if pilot.D.shape[0] != m or pilot.G.shape[1] - pilot.noise_inputs != ny:
        raise ValueError(f"the pilot map takes {pilot.G.shape[1] - pilot.noise_inputs} displays and gives "
                         f"{pilot.D.shape[0]} controls; the loop has {ny} and {m}")
    closed = feedback(sys, pilot, n_fed=m, n_seen=ny)  # inputs [e; pilot noises], outputs [displays; signals; u]
    signals = slice(ny, sys.C.shape[0])
    nd = sys.G.shape[1] - m
    sines = plant.sines is not None
    exogenous = slice(0, nd if sines else 0)
    noises = slice(exogenous.stop, closed.G.shape[1])
    link = closed.Phi != 0
    keep = np.flatnonzero(_closure(link, np.any(closed.G != 0, axis=1))
                          & _closure(link.T, np.any(closed.C[signals] != 0, axis=0)))
    forcing = (plant.sines.omega_rad_s, plant.disturbance.state_amplitudes) if sines else (None, None)
    return DiscreteLoop(dt, plant.discrete(dt).names, closed.Phi[np.ix_(keep, keep)], closed.G[keep, noises],
                        closed.G[keep, exogenous], closed.C[signals][:, keep], closed.D[signals, noises],
                        closed.D[signals, exogenous], *forcing)


def _closure(link: np.ndarray, start: np.ndarray) -> np.ndarray:
    """The states `start` (a mask) reaches through `link` (link[i, j]: state j feeds state i; its transpose: the
    states that feed `start`), themselves included."""
    reach, link = start.copy(), link.astype(float)
    while True:
        grown = reach | (link @ reach > 0)
        if np.array_equal(grown, reach):
            return reach
        reach = grown


def element_response(plant: DesignPlant, display: str, control: str) -> Callable[[np.ndarray], np.ndarray]:
    """omega -> d display / d control of the vehicle with every other control at trim (the axis's controlled
    element, up to the sign of the error's definition)."""
    f = plant.frequency_model
    row, col = plant.model.output_index([display])[0], plant.controls.index(control)
    b, c = np.column_stack([f.B_u[:, col], f.B_z[:, col]]), f.C_v[row:row + 1]

    def response(w: np.ndarray) -> np.ndarray:  # one column of `FrequencyLoop.plant_response`'s P_yu
        w = np.atleast_1d(np.asarray(w, float))
        lag = np.exp(-1j * w * f.delay_s)
        x = f.resolvent.apply(w, b, c)[:, 0]  # c (jwI - A)^-1 [b_u, b_z]
        return x[:, 0] + x[:, 1] * lag + f.D_u[row, col] + f.D_z[row, col] * lag
    return response


def element_delay_s(plant: DesignPlant, display: str, control: str) -> float:
    """The pure delay of `display`'s response to `control`: the vehicle's transport delay when the display
    sees the control only through it (no undelayed path: no feedthrough of u, no predictor state), else 0
    (a predictor's display responds at once)."""
    f = plant.frequency_model
    if f.delay_s == 0:
        return 0.0
    i, j = plant.model.output_index([display])[0], plant.controls.index(control)
    nv = plant.vehicle.system.A.shape[0]
    undelayed = f.D_u[i, j] != 0 or np.any(f.C_v[i, nv:] != 0)
    return 0.0 if undelayed else f.delay_s


class FrequencyLoop:
    """The design plant closed by a describing function Y(jw): (n_omega, n_controls, n_displays)."""

    #: the grid of the integrals
    omega = OMEGA

    def __init__(self, plant: DesignPlant, displays: Sequence[str], describing_function: Callable[[np.ndarray], np.ndarray]):
        self.plant, self.displays, self.Y = plant, tuple(displays), describing_function
        mdl = plant.model
        self.names = mdl.output_names + list(plant.controls)
        self._f = plant.frequency_model  # the transport delay exact
        self._disp = mdl.output_index(list(displays))

    def plant_response(self, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(P_yu, P_yd): the plant's outputs per unit control and per unit disturbance state, shapes
        (n_omega, n_outputs, n_controls) and (n_omega, n_outputs, n_d); a transport delay tau exact,
        z = e^{-j omega tau} u (`plant.FrequencyModel`)."""
        f = self._f
        n_u = f.B_u.shape[1]
        w = np.asarray(omega, float)
        lag = np.exp(-1j * w * f.delay_s)[:, None, None]
        R = f.resolvent.apply(w, np.hstack([f.B_u, f.B_z, f.A_d]), f.C_v)  # C_v (jwI - A)^-1 [B_u, B_z, A_d]
        return (R[:, :, :n_u] + R[:, :, n_u:2 * n_u] * lag + f.D_u + f.D_z * lag, R[:, :, 2 * n_u:] + f.C_d)

    def display_rows(self, names: Sequence[str]) -> list[int]:
        return self.plant.model.output_index(list(names))

    def transfers(self, omega: np.ndarray, Y: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(T_d, T_n): every signal (outputs, then controls) per unit disturbance state and per unit
        remnant of each control, shapes (n_omega, n_signals, n_d) and (n_omega, n_signals, n_controls); Y the
        describing function at omega when given (evaluated here otherwise)."""
        n_u = self._f.B_u.shape[1]
        Pyu, Pyd = self.plant_response(omega)
        Y = self.Y(np.asarray(omega, float)) if Y is None else Y
        S = np.linalg.inv(np.eye(n_u) - Y @ Pyu[:, self._disp])  # u = S (Y P_ed x_d + n)
        Tud = S @ Y @ Pyd[:, self._disp]
        return (np.concatenate([Pyd + Pyu @ Tud, Tud], axis=1), np.concatenate([Pyu @ S, S], axis=1))

    @cached_property
    def _on_grid(self) -> tuple[np.ndarray | None, np.ndarray]:
        """On OMEGA: the filtered noise's sum_k |T_d H_x,k|^2 W (n_omega, n_signals; None for sines) and |T_n|^2
        (n_omega, n_signals, n_controls), the transfers taken `GRID_BLOCK` frequencies at a time, which keeps the
        arrays in the caches (the whole grid at once: ~100 MB a response). The describing function is evaluated on
        the whole grid: it need not be pointwise (the structural pilot's averaged phase is unwrapped along it)."""
        dist = self.plant.disturbance
        Y = self.Y(OMEGA)
        noise, remnant = [], []
        for start in range(0, len(OMEGA), GRID_BLOCK):
            block = slice(start, start + GRID_BLOCK)
            w = OMEGA[block]
            T_d, T_n = self.transfers(w, Y[block])
            remnant.append(np.abs(T_n) ** 2)
            if dist.sines is None:  # the filter's state responses to its noise inputs: their powers add
                H_x = dist.filter.state_responses(w)
                noise.append(np.sum(np.abs(np.einsum("fsd,fdk->fsk", T_d, H_x)) ** 2, axis=2) * dist.filter.intensity)
        return (np.concatenate(noise) if noise else None), np.concatenate(remnant)

    def disturbance_mean_squares(self) -> np.ndarray:
        """E[s^2] of every signal from the disturbance alone: the sum over the sines of |T_d g|^2 / 2,
        or (1/pi) int_0^inf sum_k |T_d H_x,k|^2 W dw for the filtered noise (H_x,k the filter's state response to
        noise input k)."""
        dist = self.plant.disturbance
        if dist.sines is not None:
            T_d, _ = self.transfers(dist.sines.omega_rad_s)
            return np.sum(np.abs(np.einsum("fsd,fd->fs", T_d, dist.state_amplitudes)) ** 2, axis=0) / 2
        power, _ = self._on_grid
        return np.trapezoid(power * OMEGA[:, None], np.log(OMEGA), axis=0) / np.pi

    def forcing_responses(self) -> list[tuple["Forcing", np.ndarray]]:
        """Each of the vehicle's forcings (`plant.Forcing`) with the complex amplitude of every signal's steady-state
        response (outputs, then controls), per unit state forcing g at w (w = 0 taken at FORCING_DC_RAD_S: the vehicle
        may have free integrators): the closed loop solved at w at once,
        [jwI - A, -B(w); -Y C_e, I - Y D_e(w)] [x; u] = [g; 0], B(w) = B_u + B_z e^{-jw tau} (D likewise), s = C_v x +
        D(w) u. Not through the open loop's (jwI - A)^-1, singular at the vehicle's undamped modes: a forcing at the
        A-4's turn rate sits on its heading mode, and P_sf + P_su S Y P_ef there cancels huge terms."""
        f = self._f
        n_u, n = f.B_u.shape[1], f.A.shape[0]
        out = []
        for forcing in self.plant.vehicle.forcing:
            w = max(forcing.omega_rad_s, FORCING_DC_RAD_S)
            lag = np.exp(-1j * w * f.delay_s)
            B, D = f.B_u + f.B_z * lag, f.D_u + f.D_z * lag
            Y = self.Y(np.array([w]))[0]
            loop = np.block([[1j * w * np.eye(n) - f.A, -B], [-Y @ f.C_v[self._disp], np.eye(n_u) - Y @ D[self._disp]]])
            g = np.zeros(n + n_u, complex)
            g[:len(forcing.amplitude)] = forcing.amplitude
            x_u = np.linalg.solve(loop, g)
            x, u = x_u[:n], x_u[n:]
            out.append((forcing, np.concatenate([f.C_v @ x + D @ u, u])))
        return out

    def forcing_mean_squares(self) -> np.ndarray:
        """E[s^2] of every signal from the vehicle's forcings (zero without any)."""
        total = np.zeros(len(self.names))
        for forcing, response in self.forcing_responses():
            total += forcing.mean_square(response)
        return total

    def remnant_mean_squares(self, spectra: np.ndarray) -> np.ndarray:
        """E[s^2] of every signal per remnant source: spectra (n_omega on `omega`, n_controls) are the
        two-sided PSDs injected at each control; returns (n_signals, n_controls)."""
        _, gain = self._on_grid
        return np.trapezoid(gain * spectra[:, None, :] * OMEGA[:, None, None], np.log(OMEGA), axis=0) / np.pi
