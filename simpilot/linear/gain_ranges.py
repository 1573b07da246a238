"""Whether a discrete loop M(K) = M0 + K u v' is stable at a gain K, by D-decomposition.

A rank-one gain moves the loop's eigenvalues along a root locus: det(zI - M(K)) = det(zI - M0) (1 - K G(z))
with G(z) = v' (zI - M0)^-1 u, so an eigenvalue lies on a boundary point z exactly at K = 1 / G(z), where
G(z) is real. The boundary is that of the counted region of `discrete.growth_rate`: the poles
s = ln(z) / dt with Re s >= 0 and |s| >= slowest_rad_s (sigma), i.e. the imaginary axis s = j w for
w in [sigma, pi/dt] and the quarter circle s = sigma e^{j phi}, phi in [0, pi/2] (their mirror images
give the conjugate poles). The count of counted poles at one gain kappa (the geometric mean of the bounds)
is carried through the boundary gains in order, each adding or removing its poles by the direction in
which the locus crosses: ds/dK = -G / (K G'(z) z dt), into the region when Re ds/dK > 0 on the axis and
Re(conj(s) ds/dK) > 0 on the circle. A crossing at a complex z moves a conjugate pair; at z = e^{sigma dt}
and z = -1, where G is real for every real loop, a single real pole.

G comes from the eigenvalues of M0 and M(kappa) (`LoopTransfer`) on a contour grid refined until G's phase
turns by at most pi/4 between neighbours, so that every passage of G through the positive real axis lies
between two samples; each is then solved to rounding by regula falsi (the Illinois variant) on Im G. Every
other interval the count finds stable is checked by the eigenvalues at one gain inside it. After these
few eigenvalue solves (two for a loop whose one stable range holds kappa; a scan takes one per gain), the
stability at any gain costs a search among the boundary gains.
"""

from __future__ import annotations

import numpy as np

from ..errors import NumericalError
from .discrete import growth_rate

#: the largest phase step (rad) of G between neighbouring contour samples
PHASE_STEP = np.pi / 4
#: share of the contour parameter given to the quarter circle (the rest is the imaginary axis)
CIRCLE_SHARE = 0.05


def rank_one(dM: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """u, v with dM = u v' (to rounding); NumericalError if dM is not of rank one."""
    j = int(np.argmax(np.sum(dM * dM, axis=0)))
    u = dM[:, j]
    if not np.any(u):
        raise NumericalError("the gain does not enter the loop")
    v = dM.T @ u / (u @ u)
    if np.max(np.abs(dM - np.outer(u, v))) > 1e-9 * np.max(np.abs(dM)):
        raise NumericalError("the gain enters the loop with rank above one")
    return u, v


class LoopTransfer:
    """G(z) = v' (zI - M0)^-1 u and G'(z) on arrays of z from the poles lambda of M0 and mu of M0 + kappa u v':
    1 - kappa G(z) = prod (z - mu_i) / (z - lambda_i) (the determinant identity above), so that
    G' = -(1 - kappa G) sum (1/(z - mu_i) - 1/(z - lambda_i)) / kappa. Computed eigenvalues are exact for a
    matrix within rounding of the true one, so the products are accurate wherever zI - M0 is well
    conditioned, even where the eigenvalues themselves are not (the open delay register's defective zero)."""

    def __init__(self, M0: np.ndarray, u: np.ndarray, v: np.ndarray, kappa: float):
        self.kappa = kappa
        self.lam = np.linalg.eigvals(M0).astype(complex)
        self.mu = np.linalg.eigvals(M0 + kappa * np.outer(u, v)).astype(complex)

    def _ratio(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """1 - kappa G(z) and the differences z - mu_i, z - lambda_i (one row per z)."""
        z = np.asarray(z, complex).reshape(-1, 1)
        dmu, dlam = z - self.mu, z - self.lam
        with np.errstate(divide="ignore", invalid="ignore"):  # infinite or NaN at a pole of M0
            return np.prod(dmu / dlam, axis=1), dmu, dlam

    def __call__(self, z: np.ndarray) -> np.ndarray:
        return (1.0 - self._ratio(z)[0]) / self.kappa

    def with_derivative(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """G and G' at z (infinite or NaN at a pole of M0)."""
        ratio, dmu, dlam = self._ratio(z)
        with np.errstate(divide="ignore", invalid="ignore"):
            return (1.0 - ratio) / self.kappa, -ratio * np.sum(1.0 / dmu - 1.0 / dlam, axis=1) / self.kappa


class Contour:
    """The boundary's upper half as s(t), t in [0, 1]: the quarter circle s = sigma e^{j phi} for
    t < CIRCLE_SHARE, then the imaginary axis from j sigma to j pi/dt (quadratic in t: denser at low w)."""

    def __init__(self, dt: float, sigma: float):
        self.dt, self.sigma = dt, sigma
        self.share = CIRCLE_SHARE if sigma > 0 else 0.0

    def s(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, float)
        on_axis = np.clip((t - self.share) / (1 - self.share), 0.0, 1.0)
        w = self.sigma + (np.pi / self.dt - self.sigma) * on_axis**2
        if self.share == 0:
            return 1j * w
        phi = np.clip(t / self.share, 0.0, 1.0) * np.pi / 2
        return np.where(t < self.share, self.sigma * np.exp(1j * phi), 1j * w)

    def z(self, t: np.ndarray) -> np.ndarray:
        return np.exp(self.s(t) * self.dt)


def _samples(G: LoopTransfer, contour: Contour, n_states: int) -> tuple[np.ndarray, np.ndarray]:
    """Contour parameters (the circle's ends among them) and G there, refined until G's phase turns by at most
    PHASE_STEP between neighbours, measured both by its change and by |G'/G| |dz| at either end (a pole or zero
    of G close to the contour between two samples turns it fast there however little its net change), or the
    parameter step reaches rounding (a pole or zero on the contour)."""
    m = 4 * n_states + 32
    t = np.unique(np.concatenate([np.linspace(0.0, contour.share, 17), np.linspace(contour.share, 1.0, m)]))
    z = contour.z(t)
    g, dg = G.with_derivative(z)
    with np.errstate(divide="ignore", invalid="ignore"):  # a pole of M0 on the contour: refined to rounding
        while True:
            rate = np.abs(dg / g)
            turn = np.maximum(np.abs(np.angle(g[1:] / g[:-1])), np.maximum(rate[1:], rate[:-1]) * np.abs(np.diff(z)))
            coarse = np.flatnonzero(~(turn <= PHASE_STEP) & (np.diff(t) > 1e-14))
            if coarse.size == 0:
                return t, g
            mid = 0.5 * (t[coarse] + t[coarse + 1])
            z_mid = contour.z(mid)
            g_mid, dg_mid = G.with_derivative(z_mid)
            t, z = np.insert(t, coarse + 1, mid), np.insert(z, coarse + 1, z_mid)
            g, dg = np.insert(g, coarse + 1, g_mid), np.insert(dg, coarse + 1, dg_mid)


def _positive_real_passages(G: LoopTransfer, contour: Contour, t: np.ndarray, g: np.ndarray) -> np.ndarray:
    """The contour parameters strictly inside (0, 1) where G crosses the positive real axis, each solved
    from its bracket of samples by the Illinois method on Im G (at the contour's ends z is real, and so is G:
    its rounding there is no crossing)."""
    g = g.copy()
    g.imag[[0, -1]] = 0.0
    i = np.flatnonzero((g.real[:-1] > 0) & (g.real[1:] > 0) & (np.sign(g.imag[:-1]) * np.sign(g.imag[1:]) < 0))
    a, b, fa, fb = t[i], t[i + 1], g.imag[i], g.imag[i + 1]
    side = np.zeros(i.size)  # the end replaced last: -1 a, +1 b (replaced twice running, the other end's f halves)
    for _ in range(200):
        k = np.flatnonzero(b - a > 1e-13)
        if k.size == 0:
            break
        c = np.clip(b[k] - fb[k] * (b[k] - a[k]) / (fb[k] - fa[k]), a[k], b[k])
        fc = G(contour.z(c)).imag
        new_a, new_b = np.sign(fc) == np.sign(fa[k]), np.sign(fc) == np.sign(fb[k])
        fb[k] = np.where(new_a & (side[k] == -1), 0.5 * fb[k], fb[k])
        fa[k] = np.where(new_b & (side[k] == 1), 0.5 * fa[k], fa[k])
        a[k], fa[k] = np.where(new_b, a[k], c), np.where(new_b, fa[k], fc)  # fc == 0 closes both ends on c
        b[k], fb[k] = np.where(new_a, b[k], c), np.where(new_a, fb[k], fc)
        side[k] = np.where(new_a, -1, 1)
    return 0.5 * (a + b)


def boundary_gains(G: LoopTransfer, dt: float, slowest_rad_s: float, n_states: int) -> tuple[np.ndarray, np.ndarray]:
    """The gains K > 0 at which poles of M0 + K u v' cross the boundary, and the signed number of poles
    each brings into the counted region (+-2 for a conjugate pair, +-1 for a real pole)."""
    contour = Contour(dt, slowest_rad_s)
    t, g = _samples(G, contour, n_states)
    t_cross = _positive_real_passages(G, contour, t, g)
    z = np.concatenate([contour.z(t_cross), [np.exp(slowest_rad_s * dt), -1.0]])
    poles = np.concatenate([np.full(t_cross.size, 2), [1, 1]])
    on_circle = np.concatenate([t_cross < contour.share, [slowest_rad_s > 0, False]])
    gz, dg = G.with_derivative(z)
    keep = (gz.real > 0) & np.isfinite(gz) & np.isfinite(dg) & (dg != 0)
    gz, dg, z, poles, on_circle = gz[keep], dg[keep], z[keep], poles[keep], on_circle[keep]
    K = 1.0 / gz.real
    ds_dK = -gz / (K * dg * z * dt)
    s = np.log(z.astype(complex)) / dt
    inward = np.where(on_circle, (np.conj(s) * ds_dK).real, ds_dK.real)
    return K, poles * np.sign(inward)


def counted_poles(z: np.ndarray, dt: float, slowest_rad_s: float) -> int:
    """The poles z in `growth_rate`'s counted region (Re s >= 0, |s| >= slowest_rad_s, z != 0)."""
    with np.errstate(divide="ignore"):
        s = np.log(z.astype(complex)) / dt
    return int(np.sum((np.abs(z) > 1e-300) & (np.abs(s) >= slowest_rad_s) & (s.real >= 0)))


class GainStability:
    """Whether M0 + K dM (dM of rank one) is stable by `growth_rate`, for gains K in bounds = (lo, hi), read
    off the root locus: the boundary gains in (lo, hi) and the count of counted poles between them (the
    module's docstring). Call it on an array of gains for their flags."""

    def __init__(self, M0: np.ndarray, dM: np.ndarray, dt: float, slowest_rad_s: float, bounds: tuple[float, float]):
        lo, hi = bounds
        u, v = rank_one(dM)
        kappa = np.sqrt(lo * hi)
        G = LoopTransfer(M0, u, v, kappa)
        K, step = boundary_gains(G, dt, slowest_rad_s, M0.shape[0])
        order = np.argsort(K)
        K, step = K[order], step[order]
        inside = (K > lo) & (K < hi)
        self.edges, step = K[inside], step[inside]
        passed = np.concatenate([[0], np.cumsum(step)])  # poles brought in from lo to each interval
        at_kappa = int(np.searchsorted(self.edges, kappa))
        count = counted_poles(G.mu, dt, slowest_rad_s) + passed - passed[at_kappa]
        if np.any(count < 0):
            raise NumericalError("the root locus lost count of the loop's unstable poles")
        self.stable = count == 0
        bounded = np.concatenate([[lo], self.edges, [hi]])
        probes = np.sqrt(bounded[:-1] * bounded[1:])  # one gain inside each interval between boundary gains
        others = np.flatnonzero(self.stable & (np.arange(self.stable.size) != at_kappa))
        if np.any(growth_rate(M0 + probes[others, None, None] * dM, dt, slowest_rad_s) >= 0):
            raise NumericalError("the root locus and the eigenvalues disagree on the loop's stable gains")

    def __call__(self, K: np.ndarray) -> np.ndarray:
        return self.stable[np.searchsorted(self.edges, np.atleast_1d(K))]
