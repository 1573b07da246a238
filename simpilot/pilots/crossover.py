"""McRuer crossover-model pilot (seed 002), one channel per axis.

Mathematics: Y_p(s) = K (T_L s + 1) / (T_I s + 1) e^{-tau s} from a displayed error to a
control, chosen so that Y_p Y_c ~ omega_c e^{-tau_e s} / s near crossover.

Realisation: the displays are sampled and held each tick; each channel delays its held
error by tau exactly (integer and fractional ticks) and passes it through the lead-lag,
discretised exactly (`statespace.zoh` with input delay). State-space of the lead-lag:
x' = (e - x) / T_I,  u = K [(1 - T_L/T_I) x + (T_L/T_I) e]; a pure gain when T_I = T_L = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from ..statespace import zoh
from ..task import Task, pilot_axes


@dataclass(frozen=True)
class CrossoverAxis:
    display: str
    control: str
    gain: float
    lead_s: float
    lag_s: float
    delay_s: float

    def __post_init__(self) -> None:
        if self.lead_s > 0 and self.lag_s == 0:
            raise ConfigError(
                f"crossover axis {self.display}->{self.control}: a lead without a lag is improper; "
                "give lag_s > 0"
            )

    def frequency_response(self, omega_rad_s: np.ndarray) -> np.ndarray:
        """Y_p(j omega) = K (j omega T_L + 1) / (j omega T_I + 1) e^{-j omega tau}."""
        s = 1j * np.asarray(omega_rad_s, float)
        return self.gain * (self.lead_s * s + 1) / (self.lag_s * s + 1) * np.exp(-self.delay_s * s)

    def state_space(self) -> tuple[float, float, float, float]:
        """(a, b, c, d) of x' = a x + b e, u = c x + d e."""
        if self.lag_s == 0:
            return -1.0, 0.0, 0.0, self.gain  # pure gain: a decoupled, unused state
        ratio = self.lead_s / self.lag_s
        return -1.0 / self.lag_s, 1.0 / self.lag_s, self.gain * (1 - ratio), self.gain * ratio


def read_axes(task: Task) -> list[CrossoverAxis]:
    return [CrossoverAxis(display=display, control=control, gain=a.number("gain"),
                          lead_s=a.number("lead_s", 0.0, nonnegative=True),
                          lag_s=a.number("lag_s", 0.0, nonnegative=True),
                          delay_s=a.number("delay_s", nonnegative=True))
            for a, display, control in pilot_axes(task, "crossover")]


class CrossoverPilot:
    """Batch realisation of independent crossover channels (one state per channel)."""

    name = "crossover"

    def __init__(self, axes: list[CrossoverAxis], displays: tuple[str, ...], controls: tuple[str, ...], dt: float):
        self.axes = axes
        self.dt = dt
        self.displays = displays
        self._in = np.array([displays.index(a.display) for a in axes])
        self._out = np.array([controls.index(a.control) for a in axes])
        self.n_controls = len(controls)
        abcd = np.array([a.state_space() for a in axes])
        A, B = np.diag(abcd[:, 0]), np.diag(abcd[:, 1])
        self._c, self._d = abcd[:, 2], abcd[:, 3]
        disc = zoh(A, B, dt, np.array([a.delay_s for a in axes]))
        self._phi = np.diag(disc.Phi).copy()  # diagonal system: per-channel scalars
        self._g_late = np.diag(disc.G_late).copy()
        self._g_early = np.diag(disc.G_early).copy()
        self._ticks = disc.delay_ticks
        self._depth = int(self._ticks.max()) + 1  # slots not yet written hold 0: errors before t = 0
        self._channels = np.arange(len(axes))

    @classmethod
    def from_task(cls, task: Task) -> "CrossoverPilot":
        return cls(read_axes(task), task.displays, task.controls, task.dt_s)

    def reset(self, rng: np.random.Generator, n_replicas: int) -> None:
        n_ch = len(self.axes)
        # channel-major layout (channel, replica): each delayed sample is one contiguous row
        self.x = np.zeros((n_ch, n_replicas))
        self._history = np.zeros((self._depth, n_ch, n_replicas))  # ring buffer of held errors
        self._k = 0
        self._u = np.zeros((n_replicas, self.n_controls))

    def step(self, displays: np.ndarray) -> np.ndarray:
        k, depth = self._k, self._depth
        self._history[k % depth] = displays[:, self._in].T
        late = self._history[(k - self._ticks) % depth, self._channels]
        # e[k-d+1]; for d = 0 its coefficient is zero and the current sample stands in
        early = self._history[(k - np.maximum(self._ticks - 1, 0)) % depth, self._channels]
        out = self._c[:, None] * self.x + self._d[:, None] * late
        self.x = self._phi[:, None] * self.x + self._g_late[:, None] * late + self._g_early[:, None] * early
        self._k += 1
        self._u[:, self._out] = out.T
        return self._u


@dataclass(frozen=True)
class DiscreteClosedLoop:
    """s[k+1] = M s[k] + N d[k];  output_k = H[name] @ s[k] + J[name] @ d[k].

    s = [vehicle states; channel states; display history e[k-1..k-D]], d = disturbance states.
    Built from the same discretisation the time-domain pilot runs, so it is the loop's own
    linear map, not an approximation of it.
    """

    M: np.ndarray
    N: np.ndarray
    H: dict[str, np.ndarray]
    J: dict[str, np.ndarray]

    def spectral_radius(self) -> float:
        return float(np.max(np.abs(np.linalg.eigvals(self.M))))

    def response(self, name: str, omega_rad_s: float, d_amplitude: np.ndarray, dt: float) -> complex:
        """Steady-state complex amplitude of `name` when d[k] = Im(d_amplitude e^{j omega k dt})."""
        z = np.exp(1j * omega_rad_s * dt)
        s = np.linalg.solve(z * np.eye(self.M.shape[0]) - self.M, self.N @ d_amplitude)
        return complex(self.H[name] @ s + self.J[name] @ d_amplitude)


def closed_loop(task: Task, pilot: CrossoverPilot) -> DiscreteClosedLoop:
    """The vehicle (exact ZOH) closed by the crossover channels, as one discrete linear map."""
    m = task.aircraft.model
    iv, idist = task.vehicle_index, task.disturbance_index
    veh = zoh(m.A[np.ix_(iv, iv)], m.B[iv], task.dt_s)
    disp = m.output_index(list(task.displays))
    if np.any(m.D[disp]):
        raise ConfigError("closed_loop needs displays without control feedthrough")
    nv, nch, depth = len(iv), len(pilot.axes), int(pilot._ticks.max())
    ns, nd = nv + nch + depth * nch, len(idist)
    Ce = m.C[np.ix_(disp, iv)][pilot._in]
    Ced = m.C[np.ix_(disp, idist)][pilot._in]

    def error(m_back: int, j: int) -> tuple[np.ndarray, np.ndarray]:
        """e_j[k - m_back] as a row over s and over d."""
        rs, rd = np.zeros(ns), np.zeros(nd)
        if m_back == 0:
            rs[:nv], rd[:] = Ce[j], Ced[j]
        else:
            rs[nv + nch + (m_back - 1) * nch + j] = 1.0
        return rs, rd

    M, N = np.zeros((ns, ns)), np.zeros((ns, nd))
    u_s, u_d = np.zeros((len(m.inputs), ns)), np.zeros((len(m.inputs), nd))
    controls = np.array(m.input_index(list(task.controls)))
    for j in range(nch):
        late_s, late_d = error(int(pilot._ticks[j]), j)
        early_s, early_d = error(max(int(pilot._ticks[j]) - 1, 0), j)
        col = controls[pilot._out[j]]
        u_s[col] += late_s * pilot._d[j]
        u_s[col, nv + j] += pilot._c[j]
        u_d[col] += late_d * pilot._d[j]
        zrow = nv + j
        M[zrow, zrow] = pilot._phi[j]
        M[zrow] += pilot._g_late[j] * late_s + pilot._g_early[j] * early_s
        N[zrow] += pilot._g_late[j] * late_d + pilot._g_early[j] * early_d
        if depth:
            e0_s, e0_d = error(0, j)
            M[nv + nch + j] = e0_s
            N[nv + nch + j] = e0_d
    for i in range(1, depth):
        for j in range(nch):
            M[nv + nch + i * nch + j, nv + nch + (i - 1) * nch + j] = 1.0
    M[:nv, :nv] += veh.Phi
    M[:nv] += veh.G_late @ u_s
    N[:nv] += veh.G_late @ u_d
    H, J = {}, {}
    for name in m.output_names:
        i = m.output_index([name])[0]
        H[name] = np.concatenate([m.C[i, iv], np.zeros(ns - nv)]) + m.D[i] @ u_s
        J[name] = m.C[i, idist] + m.D[i] @ u_d
    for name, col in zip(m.input_names, range(len(m.inputs))):
        H[name], J[name] = u_s[col], u_d[col]
    return DiscreteClosedLoop(M, N, H, J)
