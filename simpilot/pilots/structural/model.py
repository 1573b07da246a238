"""Hess's structural model of the adaptive pilot (seed 003): the mathematics.

Fig. 1 of the seed is not printed. The block diagram used here is read from the text:

    e -> Y_de -> e_d -+- K_e ------------------------ (switch 0) -+
                      +- s e^{-tau_1 s} K_edot ----- (switch 1) -+-> e^{-tau_0 s} -> u_c
    u_c -> (+) -> Y_P1 Y_pn -> u_delta -> Y_c -> m,   e = d - m
            ^- (Y_f + Y_m) u_delta  (both fed back negatively)

    Y_pn = w_n^2 / (s^2 + 2 z_n w_n s + w_n^2)   open-loop neuromuscular dynamics
    Y_f  = K_1 s / (s + 1/T_1)                    muscle-spindle washout ("the loop involving Y_f alone")
    Y_m  = K_2 s / (s + 1/T_2)^k, T_2 = T_1       near crossover u_m ~ K_2 s^(1-k) u_delta: the rate of the
                                                  controlled-element output (Y_c ~ K/s^k) due to control
    Y_P1 = 1                                      no pulsing logic

Settled by the one quantitative property of the text: K_edot "as large as possible under the single
constraint of guaranteeing only absolute stability in the rate tracking loop". With this reading the
Table 1 gains sit within a few per cent of the critical gain of the switch-position-1 loop in five of
six cases; the alternatives (Y_m without the s, Y_m fed from the spindle output, (s + 1/T_2)^k in the
numerator) miss by factors of 2 to 100 (`rate_loop_critical_ratio`, reported by `simpilot compare hess`).

Frequency domain with the switch averaged (Eqs 1, 6, 7): |Y_p| = exp[(1 - P_1) ln|Y_p0| + P_1 ln|Y_p1|],
arg Y_p = (1 - P_1) arg Y_p0 + P_1 arg Y_p1. Output-injected remnant
Phi_nn_u = rho sigma_ed^2 / (K^2 |Y_de|^2) (1/T_3)^2 / (w^2 + (1/T_3)^2), 1/T_3 the natural frequency of
the closed-loop neuromuscular roots; the equivalent error-injected remnant is Eq. 5.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...analysis import Margins, loop_margins
from ...errors import NumericalError
from ...linear.discrete import DiscreteSystem
from ...linear.statespace import realise, whole_ticks, zoh


def polynomial(p) -> np.ndarray:
    return np.atleast_1d(np.asarray(p, float))


@dataclass(frozen=True)
class ControlledElement:
    """Y_c = gain num(s) / den(s) (descending powers)."""

    name: str
    gain: float
    num: np.ndarray
    den: np.ndarray

    def __call__(self, s: np.ndarray) -> np.ndarray:
        return self.gain * np.polyval(self.num, s) / np.polyval(self.den, s)


@dataclass(frozen=True)
class StructuralParameters:
    k: int
    K_e: float
    K_edot: float
    K2: float
    P1: float
    T1_s: float
    K1: float = 1.0
    tau_0_s: float = 0.14
    tau_1_s: float = 0.2
    omega_n_rad_s: float = 10.0
    zeta_n: float = 0.707
    rho: float = 0.38
    display_gain: float = 1.0


@dataclass(frozen=True)
class HessCase:
    name: str
    element: ControlledElement
    params: StructuralParameters


#: readings of the unprinted Fig. 1: (Y_m form, topology). "rate"/"parallel" is the one used.
Y_M_FORMS = {
    "rate": "K2 s / (s + 1/T2)^k",
    "position": "K2 / (s + 1/T2)^k",
    "numerator": "K2 (s + 1/T2)^k / s^k",
}
TOPOLOGIES = {
    "parallel": "Y_f and Y_m both driven by u_delta",
    "spindle-series": "Y_m driven by the spindle output Y_f u_delta",
}


class StructuralModel:
    """Element transfer functions and the switch-averaged pilot of one parameter set."""

    def __init__(self, p: StructuralParameters, y_m_form: str = "rate", topology: str = "parallel"):
        self.p = p
        a = 1.0 / p.T1_s
        w, z = p.omega_n_rad_s, p.zeta_n
        self.pn = (polynomial([w * w]), polynomial([1.0, 2 * z * w, w * w]))
        self.f = (polynomial([p.K1, 0.0]), polynomial([1.0, a]))
        lag = np.poly([-a] * p.k) if p.k else polynomial([1.0])
        self.m = {
            "rate": (polynomial([p.K2, 0.0]), lag),
            "position": (polynomial([p.K2]), lag),
            "numerator": (p.K2 * lag, np.poly([0.0] * p.k) if p.k else polynomial([1.0])),
        }[y_m_form]
        self.topology = topology

    # --- elements ------------------------------------------------------------------------------
    @staticmethod
    def _eval(tf, s):
        return np.polyval(tf[0], s) / np.polyval(tf[1], s)

    def Y_pn(self, s):
        return self._eval(self.pn, s)

    def Y_f(self, s):
        return self._eval(self.f, s)

    def Y_m(self, s):
        return self._eval(self.m, s)

    def inner_tf(self) -> tuple[np.ndarray, np.ndarray]:
        """u_c -> u_delta: Y_pn / (1 + Y_pn (Y_f + Y_m)) as (num, den)."""
        (npn, dpn), (nf, df), (nm, dm) = self.pn, self.f, self.m
        if self.topology == "parallel":  # H = Y_f + Y_m
            fb_num, fb_den = np.polyadd(np.polymul(nf, dm), np.polymul(nm, df)), np.polymul(df, dm)
        else:  # H = Y_f (1 + Y_m)
            fb_num, fb_den = np.polymul(nf, np.polyadd(dm, nm)), np.polymul(df, dm)
        num = np.polymul(npn, fb_den)
        den = np.polyadd(np.polymul(dpn, fb_den), np.polymul(npn, fb_num))
        return num, den

    def inner(self, s):
        num, den = self.inner_tf()
        return np.polyval(num, s) / np.polyval(den, s)

    def neuromuscular_frequency(self) -> float:
        """1/T_3: undamped natural frequency of the closed-loop neuromuscular roots: the complex
        pair nearest w_n, or, when the inner loop is overdamped (Y_c = K: Y_m = K_2 s), the
        quadratic factor of its two largest real roots, sqrt(r1 r2)."""
        roots = np.roots(self.inner_tf()[1])
        cplx = roots[np.abs(roots.imag) > 1e-9]
        if cplx.size:
            return float(np.abs(cplx[np.argmin(np.abs(np.abs(cplx) - self.p.omega_n_rad_s))]))
        r = np.sort(np.abs(roots.real))[-2:]
        return float(np.sqrt(r[0] * r[1]))

    def pilot(self, s, position: int):
        """Y_p,i(s): e -> u_delta with the switch held in position i (0: error, 1: error rate)."""
        p = self.p
        path = p.K_e if position == 0 else p.K_edot * s * np.exp(-p.tau_1_s * s)
        return p.display_gain * path * np.exp(-p.tau_0_s * s) * self.inner(s)

    def averaged(self, omega: np.ndarray) -> np.ndarray:
        """Eqs 6-7: log magnitudes and (unwrapped) phases averaged with weights 1 - P1, P1."""
        s = 1j * np.asarray(omega, float)
        y0, y1 = self.pilot(s, 0), self.pilot(s, 1)
        P1 = self.p.P1
        mag = np.exp((1 - P1) * np.log(np.abs(y0)) + P1 * np.log(np.abs(y1)))
        phase = (1 - P1) * np.unwrap(np.angle(y0)) + P1 * np.unwrap(np.angle(y1))
        return mag * np.exp(1j * phase)

    # --- remnant -------------------------------------------------------------------------------
    def remnant_shape(self, omega: np.ndarray) -> np.ndarray:
        """(1/T_3)^2 / (w^2 + (1/T_3)^2)."""
        b = self.neuromuscular_frequency()
        return b * b / (np.asarray(omega) ** 2 + b * b)

    def output_remnant(self, omega, element: ControlledElement, sigma_ed2: float) -> np.ndarray:
        """Phi_nn_u (two-sided PSD)."""
        return self.p.rho * sigma_ed2 / (element.gain**2 * self.p.display_gain**2) * self.remnant_shape(omega)

    def error_remnant(self, omega, element: ControlledElement, sigma_ed2: float) -> np.ndarray:
        """Eq. 5: [Phi_nn_u / |1 + Y_p,i Y_c|^2]' |1 + Y_p Y_c|^2 / |Y_p|^2."""
        s = 1j * np.asarray(omega, float)
        yc = element(s)
        phi_u = self.output_remnant(omega, element, sigma_ed2)
        P1 = self.p.P1
        avg = (1 - P1) * phi_u / np.abs(1 + self.pilot(s, 0) * yc) ** 2 + P1 * phi_u / np.abs(1 + self.pilot(s, 1) * yc) ** 2
        yp = self.averaged(omega)
        return avg * np.abs(1 + yp * yc) ** 2 / np.abs(yp) ** 2

    # --- loop properties -----------------------------------------------------------------------
    def margins(self, element: ControlledElement) -> tuple[Margins, float]:
        """Crossover (first 0 dB crossing) and phase margin of the averaged open loop Y_p Y_c, and
        the effective delay tau_e = (pi/2 - PM) / w_c of the crossover model w_c e^{-tau_e s} / s."""
        w = np.logspace(-2, 2, 8000)
        mg = loop_margins(w, self.averaged(w) * element(1j * w), crossing="first")
        tau_e = (np.pi / 2 - np.radians(mg.phase_margin_deg)) / mg.crossover_rad_s
        return mg, float(tau_e)

    def loop_tf(self, element: ControlledElement, position: int) -> tuple[np.ndarray, np.ndarray, float]:
        """The loop with the switch held, without its pilot gain (K_e or K_edot): N/D and its delay.
        Position 0: Y_de G_inner Y_c, delay tau_0; position 1: s Y_de G_inner Y_c (common s
        cancelled), delay tau_0 + tau_1."""
        num, den = self.inner_tf()
        if position == 1:
            num = np.polymul([1.0, 0.0], num)
        N = np.trim_zeros(self.p.display_gain * element.gain * np.polymul(num, element.num), "f")
        D = np.trim_zeros(np.polymul(den, element.den), "f")
        while abs(N[-1]) < 1e-15 and abs(D[-1]) < 1e-15:
            N, D = N[:-1], D[:-1]
        return N, D, self.p.tau_0_s + (self.p.tau_1_s if position == 1 else 0.0)


class _RightHalfPlaneZeros:
    """Zeros of D(s) + K N(s) e^{-tau s} in Re s > 0 for any K (argument principle along the imaginary
    axis: Z = deg D / 2 - Delta arg f(j w)|_0^inf / pi, the tail beyond W taken from D's roots). The
    polynomials and the delay are evaluated once per frequency grid (its top W depends on K)."""

    def __init__(self, N: np.ndarray, D: np.ndarray, tau: float):
        self.N, self.D, self.tau = N, D, tau
        self.roots = np.roots(D)
        self.W0 = max(1e3, 100 * np.max(np.abs(self.roots), initial=1.0))
        self._grids: dict[float, tuple] = {}

    def __call__(self, K: float) -> int:
        N, D, W = self.N, self.D, self.W0
        while abs(K * np.polyval(N, 1j * W) / np.polyval(D, 1j * W)) > 1e-8:
            W *= 4
        if W not in self._grids:
            s = 1j * np.concatenate([[0.0], np.logspace(-4, np.log10(W), 40000)])
            tail = float(np.sum(np.pi / 2 - np.angle(1j * W - self.roots)))
            self._grids[W] = (np.polyval(D, s), np.polyval(N, s), np.exp(-self.tau * s), tail)
        d, n, delay, tail = self._grids[W]
        f = d + K * n * delay
        turned = float(np.sum(np.angle(f[1:] * f[:-1].conj())))  # the unwrapped phase change, step by step
        return int(round((len(D) - 1) / 2 - (turned + tail) / np.pi))


def critical_gains(N: np.ndarray, D: np.ndarray, tau: float) -> list[tuple[float, float]]:
    """Intervals of K > 0 for which 1 + K N/D e^{-tau s} = 0 has no zero in Re s > 0 (D-decomposition).

    Zeros cross the imaginary axis only where the Nyquist curve of N/D e^{-tau s} crosses the negative real
    axis, at K = -1 / crossing; at each such gain a conjugate pair (a real zero at s = 0) moves into Re s > 0
    or out of it as Re ds/dK, ds/dK = -N e^{-tau s} / (D' + K (N' - tau N) e^{-tau s}), is positive or
    negative. The count is taken once by the argument principle below the first crossing and carried across
    the rest; every interval it finds stable is confirmed by the argument principle."""
    w = np.logspace(-4, 4, 200000)
    G = np.polyval(N, 1j * w) / np.polyval(D, 1j * w) * np.exp(-1j * w * tau)
    im = G.imag
    idx = np.where(np.sign(im[:-1]) != np.sign(im[1:]))[0]
    crossings = []  # (gain, zeros that enter Re s > 0 as K rises through it)
    dN, dD = np.polyder(N), np.polyder(D)
    for i in idx:
        t = im[i] / (im[i] - im[i + 1])
        re = G[i].real + t * (G[i + 1].real - G[i].real)
        if re < 0:
            K, s = -1.0 / re, 1j * (w[i] + t * (w[i + 1] - w[i]))
            crossings.append((K, 2 * _entering(N, D, dN, dD, tau, K, s)))
    d0, n0 = np.polyval(D, 0.0), np.polyval(N, 0.0)
    if d0 != 0 and n0 / d0 < 0:  # a real root crosses s = 0 at K = -D(0)/N(0) (the curve meets the axis at w = 0)
        crossings.append((-d0 / n0, _entering(N, D, dN, dD, tau, -d0 / n0, 0.0)))
    crossings.sort()
    edges = [K for K, _ in crossings]
    bounds = [0.0, *edges, np.inf]
    zeros = _RightHalfPlaneZeros(N, D, tau)

    def mid(lo, hi):
        return hi / 2 if lo == 0 else (2 * lo if hi == np.inf else np.sqrt(lo * hi))

    count = zeros(mid(bounds[0], bounds[1]))
    stable = []
    for k, (lo, hi) in enumerate(zip(bounds[:-1], bounds[1:])):
        if k:
            count += crossings[k - 1][1]
        if count == 0:
            if zeros(mid(lo, hi)) != 0:
                raise NumericalError(f"the D-decomposition of 1 + K N/D e^(-{tau:g} s) disagrees with the argument "
                                     f"principle between K = {lo:.6g} and {hi:.6g}")
            if stable and stable[-1][1] == lo:
                stable[-1] = (stable[-1][0], hi)
            else:
                stable.append((lo, hi))
    return stable


def _entering(N, D, dN, dD, tau: float, K: float, s: complex) -> int:
    """+1 when the zero of D + K N e^{-tau s} at s on the imaginary axis moves into Re s > 0 as K rises, else -1."""
    delay = np.exp(-tau * s)
    slope = -np.polyval(N, s) * delay / (np.polyval(dD, s) + K * (np.polyval(dN, s) - tau * np.polyval(N, s)) * delay)
    return 1 if slope.real > 0 else -1


def rate_loop_critical_ratio(case: HessCase, model: StructuralModel | None = None) -> float | None:
    """Critical K_edot / Table K_edot: the upper end of the stable interval nearest the Table gain
    (None when the error-rate loop is stable for no gain)."""
    model = model or StructuralModel(case.params)
    intervals = critical_gains(*model.loop_tf(case.element, 1))
    if not intervals:
        return None
    K = case.params.K_edot

    def log_distance(interval: tuple[float, float]) -> float:
        if interval[0] <= K <= interval[1]:
            return 0.0
        return min(abs(np.log(K / edge)) for edge in interval if 0 < edge < np.inf)

    return float(min(intervals, key=log_distance)[1] / K)


def auto_gain(element: ControlledElement, params: StructuralParameters) -> ControlledElement:
    """The seed gives no controlled-element gains. For `gain = "auto"`: the gain that centres the
    error (switch-0) loop in its stable range, sqrt(K_lo K_hi), or K_hi / 2 (6 dB gain margin) when
    the range starts at zero."""
    N, D, tau = StructuralModel(params).loop_tf(element, 0)
    intervals = critical_gains(params.K_e * N, D, tau)  # intervals of the gain multiplier
    if not intervals:
        raise NumericalError(f"{element.name}: the error loop is unstable for every controlled-element gain")
    finite = [(lo, hi) for lo, hi in intervals if np.isfinite(hi)]
    if not finite:
        raise NumericalError(f"{element.name}: the error loop is stable for all gains; give the gain explicitly")
    lo, hi = finite[-1]
    best = float(np.sqrt(lo * hi) if lo > 0 else hi / 2)
    return ControlledElement(element.name, best, element.num, element.den)


def inner_state_space(model: StructuralModel):
    """(A, B, C, D) of u_c -> u_delta for the time-domain realisation."""
    num, den = model.inner_tf()
    return realise(num, den)


def frozen_system(model: StructuralModel, position: int, dt: float) -> DiscreteSystem:
    """The sampled pilot with the switch held in `position` and no remnant, e[k] -> u_delta[k], as the
    realisation runs it: Y_de, then K_e (0) or the backward-difference rate delayed by tau_1 times
    K_edot (1), delayed by tau_0, into the inner loop's ZOH (u_c held over the tick)."""
    p = model.p
    A, B, C, _ = inner_state_space(model)
    inner_zoh = zoh(A, B, dt)
    inner = DiscreteSystem(inner_zoh.Phi, inner_zoh.G_late, C, np.zeros((1, 1)))
    if position == 0:
        path = DiscreteSystem.gain(p.display_gain * p.K_e)
    else:
        difference = DiscreteSystem(np.zeros((1, 1)), np.ones((1, 1)), np.array([[-1 / dt]]), np.array([[1 / dt]]))
        path = DiscreteSystem.gain(p.display_gain).then(difference).then(
            DiscreteSystem.delay(whole_ticks(p.tau_1_s, dt, "tau_1"))).then(DiscreteSystem.gain(p.K_edot))
    return path.then(DiscreteSystem.delay(whole_ticks(p.tau_0_s, dt, "tau_0"))).then(inner)


@dataclass(frozen=True)
class StructuralAxis:
    """One axis of the structural pilot: its model, the element its remnant is scaled by, and the display
    and control it joins."""

    model: StructuralModel
    element: ControlledElement
    display: str
    control: str
