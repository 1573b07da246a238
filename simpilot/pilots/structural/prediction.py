"""The structural pilot's multi-axis predictions: the design plant closed by every axis with its switch
averaged (seed 003 Eqs 6-7, `averaged_prediction`), or with the switch as a random gain whose own
injection is a remnant (`switching_prediction`); each axis's remnant scaled by its own error variance."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable

import numpy as np
import scipy.fft

from ...closed_loop import FrequencyLoop
from ...errors import NumericalError
from ...plant import DesignPlant
from .model import StructuralAxis


@dataclass(frozen=True)
class AveragedPrediction:
    """Stationary statistics of the loop with every switch averaged and the output-injected remnant of
    each axis scaled by its error variance, sigma^2 = A + B sigma^2. An axis with B_ii >= 1 has no
    such closure (its remnant alone would carry more than its error variance): its remnant is scaled
    by the remnant-free A_i instead (`running` False); the others close among themselves."""

    variance: dict[str, float]  # every linear signal and control, remnant included (deviations)
    A: np.ndarray               # remnant-free error variances of the axes
    B: np.ndarray               # error variance of axis i per unit error variance scaling axis j's remnant
    running: np.ndarray         # bool per axis: remnant follows the running error variance
    remnant_psd: np.ndarray | None = None  # (len(OMEGA), n_controls): each control's remnant PSD as scaled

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


def averaged_describing_function(plant: DesignPlant, axes: list[StructuralAxis]) -> Callable[[np.ndarray], np.ndarray]:
    """omega -> (n_omega, n_controls, n_axes): each axis's switch-averaged describing function (Hess's Eq. 5)."""
    return _per_axis(plant, [a.control for a in axes], [a.model.averaged for a in axes])


def switching_describing_function(plant: DesignPlant, axes: list[SwitchedAxis]) -> Callable[[np.ndarray], np.ndarray]:
    """omega -> (n_omega, n_controls, n_axes): each axis's mean describing function (1 - P1) Y_p0 + P1 Y_p1."""
    return _per_axis(plant, [a.axis.control for a in axes],
                     [lambda w, a=a: mean_describing_function(a.axis.model, a.switch.P1, w) for a in axes])


def _per_axis(plant: DesignPlant, controls: list[str], responses: list[Callable]) -> Callable[[np.ndarray], np.ndarray]:
    ctrl = [plant.controls.index(c) for c in controls]

    def describing_function(omega: np.ndarray) -> np.ndarray:
        Y = np.zeros((len(omega), len(plant.controls), len(ctrl)), complex)
        for i, (j, r) in enumerate(zip(ctrl, responses)):
            Y[:, j, i] = r(omega)
        return Y
    return describing_function


def averaged_prediction(plant: DesignPlant, axes: list[StructuralAxis]) -> AveragedPrediction:
    """Frequency-domain statistics of `plant` closed by `axes` with the switch averaged: u = Y(jw) e + n
    (`closed_loop.FrequencyLoop`), n each axis's remnant rho sigma_ed^2 / (K Y_de)^2 (1/T_3)^2 /
    (w^2 + (1/T_3)^2) at its control."""
    displays = [a.display for a in axes]
    ctrl = [plant.controls.index(a.control) for a in axes]
    n_u = len(plant.controls)
    loop = FrequencyLoop(plant, displays, averaged_describing_function(plant, axes))
    spectra = np.zeros((len(loop.omega), n_u))
    for a, j in zip(axes, ctrl):  # remnant PSD per unit sigma_ed^2
        spectra[:, j] = a.model.remnant_shape(loop.omega) * a.model.p.rho / (a.element.gain * a.model.p.display_gain) ** 2
    rem = loop.remnant_mean_squares(spectra)[:, ctrl]
    dist = loop.disturbance_mean_squares()
    disp = [loop.names.index(d) for d in displays]
    gains = np.array([a.model.p.display_gain for a in axes])
    A = gains**2 * dist[disp]
    B = gains[:, None] ** 2 * rem[disp]
    pred = AveragedPrediction({}, A, B, _running_axes(B))
    var = dist + rem @ pred.error_variance
    return dataclasses.replace(pred, variance=dict(zip(loop.names, map(float, var))),
                               remnant_psd=_scaled(spectra, ctrl, pred.error_variance))


# --- the switch as a random gain (issue 10, item 5) ------------------------------------------------
#
# The realisation switches the input of the tau_0 delay between K_e e_d and K_edot e_d'(t - tau_1). With
# s(t) in {0, 1} the switch position and P1 its time fraction, s = P1 + z with z zero-mean:
#
#     u_c = e^{-tau_0 s} [ (1 - P1) K_e e_d + P1 K_edot e_d'(t - tau_1) ]  +  e^{-tau_0 s} [ z(t) w(t) ],
#     w = K_edot e_d'(t - tau_1) - K_e e_d.
#
# The first term is the linear part: the *arithmetic* mean (1 - P1) Y_p0 + P1 Y_p1 of the two frozen
# pilots (Eqs 6-7 average log-magnitude and phase instead). The second is the switching's own injection:
# z is independent of the loop's inputs, so z w is uncorrelated with e_d at every lag to first order
# (the loop's feedback of z into w is the approximation) and acts as a remnant whose spectrum is the
# convolution Phi_zw = Phi_z * Phi_w / (2 pi) (R_zw = R_z R_w), injected at the control through
# e^{-tau_0 s} Y_inner. Phi_z is the spectrum of an alternating renewal process (`SwitchProcess`).
# Phi_w depends on Phi_e, which depends on the injection: a linear fixed point, solved by iteration
# together with the remnant closure.


@dataclass(frozen=True)
class SwitchProcess:
    """The realisation's switch (`block.StructuralPilot`): position-1 dwells uniform on dwell_1_s,
    position-0 dwells dwell_0_min_s plus an exponential, mean dwell_0_mean_s."""

    dwell_1_s: tuple[float, float]
    dwell_0_min_s: float
    dwell_0_mean_s: float | None  # None: never switches (P1 = 0)

    @classmethod
    def of(cls, P1: float, dwell_1_s=(0.5, 5.0), dwell_0_min_s: float = 0.5) -> "SwitchProcess":
        """The block's rule: the position-0 mean dwell that gives the time fraction P1 (at least the minimum)."""
        lo, hi = dwell_1_s
        mean0 = max((lo + hi) / 2 * (1 - P1) / P1, dwell_0_min_s) if P1 > 0 else None
        return cls((float(lo), float(hi)), float(dwell_0_min_s), mean0)

    @property
    def P1(self) -> float:
        """Expected time fraction in position 1 (the renewal-reward ratio of the mean dwells)."""
        if self.dwell_0_mean_s is None:
            return 0.0
        m1 = sum(self.dwell_1_s) / 2
        return m1 / (m1 + self.dwell_0_mean_s)

    def characteristic(self, omega: np.ndarray, position: int) -> np.ndarray:
        """E[exp(-j w T)] of a dwell T in `position`."""
        w = np.asarray(omega, float)
        if position == 1:
            lo, hi = self.dwell_1_s
            if hi - lo < 1e-12:
                return np.exp(-1j * w * lo)
            x = w * (hi - lo) / 2  # uniform: e^{-j w mid} sinc
            return np.exp(-1j * w * (lo + hi) / 2) * np.sinc(x / np.pi)
        extra = self.dwell_0_mean_s - self.dwell_0_min_s
        return np.exp(-1j * w * self.dwell_0_min_s) / (1 + 1j * w * extra)

    def spectrum(self, omega: np.ndarray) -> np.ndarray:
        """Two-sided PSD of z = s - P1 (mean square = (1/pi) int_0^inf): the alternating renewal process
        2 / ((mu_0 + mu_1) w^2) Re[(1 - phi_0)(1 - phi_1) / (1 - phi_0 phi_1)], its limit at w = 0 by
        continuity (for exponential dwells it is the telegraph process's Lorentzian)."""
        w = np.abs(np.asarray(omega, float))
        if self.dwell_0_mean_s is None:
            return np.zeros_like(w)
        mu = sum(self.dwell_1_s) / 2 + self.dwell_0_mean_s
        small = 1e-4 / mu
        wc = np.maximum(w, small)
        p0, p1 = self.characteristic(wc, 0), self.characteristic(wc, 1)
        out = 2 / (mu * wc**2) * ((1 - p0) * (1 - p1) / (1 - p0 * p1)).real
        return np.maximum(out, 0.0)


@dataclass(frozen=True)
class SwitchedAxis:
    """An axis as the realisation flies it: its switch, and its remnant scaled by the running error
    variance (`remnant_variance` None) or by a fixed sigma_ed^2."""

    axis: StructuralAxis
    switch: SwitchProcess
    remnant_variance: float | None = None


def mean_describing_function(model, P1: float, omega: np.ndarray) -> np.ndarray:
    """(1 - P1) Y_p0 + P1 Y_p1: the best linear approximation of the randomly switched pilot."""
    s = 1j * np.asarray(omega, float)
    return (1 - P1) * model.pilot(s, 0) + P1 * model.pilot(s, 1)


@dataclass(frozen=True)
class SwitchingPrediction:
    """Stationary statistics of the loop with the switch as a random gain: the mean describing function
    and, with `injection`, the switching's own remnant; each axis's output remnant scaled as flown."""

    variance: dict[str, float]      # every linear signal and control (deviations)
    error_variance: np.ndarray      # sigma_ed^2 of each axis
    remnant_variance: np.ndarray    # the sigma_ed^2 that scales each axis's output remnant
    switching_share: np.ndarray     # fraction of each axis's control variance carried by the injection
    injection: bool
    loop_gain: float                # Perron root of the injection's fixed-point map (< 1)
    remnant_psd: np.ndarray         # (len(OMEGA), n_controls): each control's output remnant's PSD as scaled
    switching_psd: np.ndarray       # (len(OMEGA), n_controls): the switching injection's PSD at each control


#: uniform grid of the convolution Phi_z * Phi_w (rad/s): resolves the azimuth loop's resonance (width
#: ~0.01 rad/s on the F-14); the injection beyond SWITCH_OMEGA_MAX is filtered by the inner loop (w_n 10)
SWITCH_D_OMEGA = 1e-3
SWITCH_OMEGA_MAX = 40.0


class Convolution:
    """The convolution of signals of `length` with one `kernel`, in `mode="same"`: `scipy.signal.fftconvolve`'s
    steps (real FFTs of next_fast_len(length + len(kernel) - 1), the centre of the full result), bit for bit (the
    tests check that), with the kernel transformed once instead of at every call, and without importing
    scipy.signal (0.9 s, scipy.stats with it)."""

    def __init__(self, length: int, kernel: np.ndarray) -> None:
        full = length + len(kernel) - 1
        self._n = scipy.fft.next_fast_len(full, True)
        self._kernel = scipy.fft.rfft(kernel, self._n)
        start = (full - length) // 2
        self._slice = slice(start, start + length)

    def same(self, signal: np.ndarray) -> np.ndarray:
        return scipy.fft.irfft(scipy.fft.rfft(signal, self._n) * self._kernel, self._n)[self._slice]


def switching_prediction(plant: DesignPlant, axes: list[SwitchedAxis], *, injection: bool = True,
                         d_omega: float = SWITCH_D_OMEGA, omega_max: float = SWITCH_OMEGA_MAX,
                         tol: float = 1e-9, max_iterations: int = 50) -> SwitchingPrediction:
    """The loop closed by every axis's mean describing function with, when `injection`, the switching
    remnant Phi_zw at each control (see the comment above `SwitchProcess`); the output remnant
    rho sigma_ed^2 / (K Y_de)^2 (1/T_3)^2 / (w^2 + (1/T_3)^2) scaled as flown. Raises NumericalError
    when the fixed point has no stationary solution (the iteration diverges)."""
    displays = [a.axis.display for a in axes]
    ctrl = [plant.controls.index(a.axis.control) for a in axes]
    n_u, n_a = len(plant.controls), len(axes)
    P1 = [a.switch.P1 for a in axes]
    loop = FrequencyLoop(plant, displays, switching_describing_function(plant, axes))
    disp = [loop.names.index(d) for d in displays]
    gains = np.array([a.axis.model.p.display_gain for a in axes])
    rho_shape = np.zeros((len(loop.omega), n_u))  # output remnant PSD per unit sigma_ed^2, log grid
    for a, j in zip(axes, ctrl):
        m = a.axis.model
        rho_shape[:, j] = m.remnant_shape(loop.omega) * m.p.rho / (a.axis.element.gain * m.p.display_gain) ** 2
    rem_log = loop.remnant_mean_squares(rho_shape)           # (n_signals, n_u) per unit sigma_ed^2
    dist_log = loop.disturbance_mean_squares()               # (n_signals,)
    fixed = np.array([np.nan if a.remnant_variance is None else a.remnant_variance for a in axes])
    running = np.isnan(fixed)

    def remnant_scaling(err: np.ndarray) -> np.ndarray:
        return np.where(running, err, fixed)

    if not injection:  # closure of the remnant alone: sigma^2 = A + B diag(scaling)
        A = gains**2 * dist_log[disp]
        B = gains[:, None] ** 2 * rem_log[disp][:, ctrl]
        x = np.where(running, 0.0, fixed)
        f = running
        if f.any():
            rhs = A[f] + B[np.ix_(f, ~f)] @ x[~f]
            M = np.eye(int(f.sum())) - B[np.ix_(f, f)]
            if np.max(np.abs(np.linalg.eigvals(B[np.ix_(f, f)]))) >= 1:
                raise NumericalError("mean-describing-function loop: the remnant closure has no stationary solution")
            x[f] = np.linalg.solve(M, rhs)
        var = dist_log + rem_log[:, ctrl] @ x
        err = gains**2 * var[disp]
        return SwitchingPrediction(dict(zip(loop.names, map(float, var))), err, x, np.zeros(n_a), False, 0.0,
                                   _scaled(rho_shape, ctrl, x), np.zeros_like(rho_shape))

    # uniform two-sided grid for the convolution; spectra are even
    w = (np.arange(int(round(omega_max / d_omega))) + 0.5) * d_omega
    T_d, T_n = loop.transfers(w)
    Te_n = np.abs(T_n[:, disp][:, :, ctrl]) ** 2 * gains[None, :, None] ** 2   # (n_w, axis i, source j)
    dist = plant.disturbance
    Phi_w_lines = []   # per axis: (omega_k, |W T_ed g|^2 / 2) of the sine lines in w
    if dist.sines is None:
        H_x = dist.filter.state_response(w)
        De = np.abs(np.einsum("fsd,fd->fs", T_d[:, disp], H_x)) ** 2 * dist.filter.intensity * gains**2
    else:
        De = np.zeros((len(w), n_a))
        Ts, _ = loop.transfers(dist.sines.omega_rad_s)
        lines = np.einsum("fsd,fd->fs", Ts[:, disp], dist.state_amplitudes) * gains
    shapes = np.stack([rho_shape[:, j] for j in ctrl], axis=1)
    shape_u = np.stack([np.interp(w, loop.omega, shapes[:, i]) for i in range(n_a)], axis=1)
    Wmag, Gmag, Sz_convolution = [], [], []
    n_w = len(w)
    offsets = np.arange(-n_w, n_w + 1) * d_omega  # kernel at whole steps: 'same' keeps the +-(k + 1/2) grid
    for i, a in enumerate(axes):
        m, p = a.axis.model, a.axis.model.p
        s = 1j * w
        Wmag.append(np.abs(p.K_edot * s * np.exp(-p.tau_1_s * s) - p.K_e) ** 2)
        Gmag.append(np.abs(np.exp(-p.tau_0_s * s) * m.inner(s)) ** 2)
        Sz_convolution.append(Convolution(2 * n_w, a.switch.spectrum(offsets)))
        if dist.sines is not None:
            Phi_w_lines.append((dist.sines.omega_rad_s, np.abs(lines[:, i]) ** 2 / 2 * np.abs(
                p.K_edot * 1j * dist.sines.omega_rad_s * np.exp(-p.tau_1_s * 1j * dist.sines.omega_rad_s) - p.K_e) ** 2))
    line_ms = np.zeros(n_a) if dist.sines is None else np.sum(np.abs(lines) ** 2 / 2, axis=0)

    def ms(spec: np.ndarray) -> np.ndarray:  # (1/pi) int_0^inf on the uniform grid (midpoints)
        return spec.sum(axis=0) * d_omega / np.pi

    run_f = running.astype(float)
    fixed_part = np.where(running, 0.0, fixed)

    def apply(x: np.ndarray, constant: bool) -> np.ndarray:
        """The fixed-point map on x = [switching PSD at each control (n_w, n_a); sigma_ed^2 (n_a)]:
        its linear part, plus the disturbance and the fixed remnants when `constant`."""
        sw, err = x[:-n_a].reshape(len(w), n_a), x[-n_a:]
        noise = shape_u * (run_f * err + (fixed_part if constant else 0.0)) + sw
        Phi_e = np.einsum("fij,fj->fi", Te_n, noise) + (De if constant else 0.0)
        new_err = ms(Phi_e) + (line_ms if constant else 0.0)
        new_sw = np.zeros_like(sw)
        for i in range(n_a):
            if P1[i] == 0:
                continue
            Phi_w = np.concatenate([(Wmag[i] * Phi_e[:, i])[::-1], Wmag[i] * Phi_e[:, i]])
            zw = Sz_convolution[i].same(Phi_w)[n_w:] * d_omega / (2 * np.pi)
            if Phi_w_lines and constant:
                spectrum = axes[i].switch.spectrum
                for om, pw in zip(*Phi_w_lines[i]):  # R_w = pw cos(w_k tau): each line spread by Phi_z
                    zw = zw + pw / 2 * (spectrum(w - om) + spectrum(w + om))
            new_sw[:, i] = Gmag[i] * zw
        return np.concatenate([new_sw.ravel(), new_err])

    from scipy.sparse.linalg import LinearOperator, eigs, gmres

    size = len(w) * n_a + n_a
    b = apply(np.zeros(size), True)
    L = LinearOperator((size, size), matvec=lambda x: apply(np.asarray(x).ravel(), False), dtype=float)
    # the injection loop's gain: the Perron root of the (nonnegative) linear map; a stationary
    # solution exists only below 1
    try:
        gain = float(np.max(np.abs(eigs(L, k=1, which="LM", tol=1e-4, maxiter=200, return_eigenvectors=False))))
    except Exception:  # noqa: BLE001 (ARPACK failing to converge: fall back to the solve's check)
        gain = float("nan")
    if gain >= 1:
        raise NumericalError(f"switching prediction: the injection loop has gain {gain:.3g} >= 1 (no stationary solution)")
    A_op = LinearOperator((size, size), matvec=lambda x: np.asarray(x).ravel() - apply(np.asarray(x).ravel(), False), dtype=float)
    x, info = gmres(A_op, b, rtol=tol, restart=60, maxiter=max_iterations, x0=b)
    if info != 0:
        raise NumericalError(f"switching prediction: the injection's fixed point did not converge (gmres {info})")
    sw, err = x[:-n_a].reshape(len(w), n_a), x[-n_a:]
    if np.min(err) <= 0 or np.min(sw) < -1e-6 * max(np.max(sw), 1e-300):
        raise NumericalError("switching prediction: the injection's fixed point is not a spectrum (no stationary solution)")
    sw = np.maximum(sw, 0.0)
    # final statistics on the log grid of the Hess prediction (the injection's spectrum is smooth)
    scale = remnant_scaling(err)
    sw_log = np.zeros((len(loop.omega), n_u))
    for i, j in enumerate(ctrl):
        sw_log[:, j] = np.interp(loop.omega, w, sw[:, i], right=0.0)
    sw_ms = loop.remnant_mean_squares(sw_log)[:, ctrl]
    var = dist_log + rem_log[:, ctrl] @ scale + sw_ms.sum(axis=1)
    u_rows = [loop.names.index(plant.controls[j]) for j in ctrl]
    share = np.array([sw_ms[u_rows[i]].sum() / var[u_rows[i]] for i in range(n_a)])
    err_final = gains**2 * var[disp]
    return SwitchingPrediction(dict(zip(loop.names, map(float, var))), err_final, scale, share, True, gain,
                               _scaled(rho_shape, ctrl, scale), sw_log)


def _scaled(shape: np.ndarray, ctrl: list[int], scaling: np.ndarray) -> np.ndarray:
    """Each axis's control column of `shape` (PSD per unit error variance) times its scaling."""
    out = shape.copy()
    out[:, ctrl] *= scaling
    return out
