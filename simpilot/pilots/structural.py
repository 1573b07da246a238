"""Hess's structural pilot in the loop (`structural_model` holds the mathematics).

Per tick k, per replica:
1. e_d[k] = Y_de e[k]; the derived rate is the backward difference (e_d[k] - e_d[k-1]) / dt
   (the seed's rate is derived, not sensed, with a computational delay tau_1);
2. the switch picks K_e e_d[k] (position 0) or K_edot e_d'[k - tau_1/dt] (position 1); it flips at
   random: position-1 dwell uniform on the experiment's [min, max] s, position-0 dwell a minimum
   plus an exponential whose mean makes the expected time fraction in position 1 equal P1;
3. the switched signal is delayed by tau_0 (exact: whole ticks) into u_c;
4. the inner closed loop Y_pn / (1 + Y_pn (Y_f + Y_m)) integrates u_c exactly (ZOH);
5. the output is u_delta + n_u, n_u a first-order noise of bandwidth 1/T_3 whose intensity
   rho sigma_ed^2 / (K^2 Y_de^2) follows a running (exponential) estimate of sigma_ed^2.
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError
from ..noise import NoiseStream
from ..statespace import whole_ticks, zoh
from .structural_model import ControlledElement, StructuralModel, inner_state_space


class StructuralPilot:
    name = "structural"

    def __init__(self, model: StructuralModel, element: ControlledElement, dt: float,
                 display: str, control: str, *, dwell_1_s=(0.5, 5.0), dwell_0_min_s: float = 0.5,
                 variance_time_constant_s: float = 10.0, initial_error_variance: float = 1.0,
                 remnant: bool = True, switch: str = "random"):
        p = model.p
        self.model, self.dt = model, dt
        self.displays = (display,)
        self.control = control
        self._d1 = whole_ticks(p.tau_1_s, dt, "tau_1")
        self._d0 = whole_ticks(p.tau_0_s, dt, "tau_0")
        A, B, C, D = inner_state_space(model)
        disc = zoh(A, B, dt)
        self._PhiT, self._GT, self._CT = disc.Phi.T.copy(), disc.G_late.T.copy(), C.T.copy()
        if np.any(D):
            raise ConfigError("the inner loop must be strictly proper")
        b = model.neuromuscular_frequency()
        self._rem_phi = np.exp(-b * dt)
        self._rem_scale = p.rho / (element.gain**2 * p.display_gain**2) * b / 2 * (1 - self._rem_phi**2)
        self._remnant = remnant
        self._noise = None
        self._alpha = dt / variance_time_constant_s  # 0 for an infinite time constant: fixed scaling
        self._var0 = initial_error_variance
        lo, hi = dwell_1_s
        if not 0 < lo <= hi:
            raise ConfigError(f"dwell_1_s must satisfy 0 < min <= max, got {dwell_1_s}")
        self._dwell1 = (lo, hi)
        self._dwell0_min = dwell_0_min_s
        mean1 = (lo + hi) / 2
        if p.P1 > 0:
            self._dwell0_mean = max(mean1 * (1 - p.P1) / p.P1, dwell_0_min_s)
        if switch not in ("random", "0", "1"):
            raise ConfigError(f"switch must be 'random', '0' or '1', got {switch!r}")
        self._switch_mode = switch

    def _draw_dwell(self, position: np.ndarray) -> np.ndarray:
        lo, hi = self._dwell1
        d1 = self._rng.uniform(lo, hi, position.shape)
        extra = self._dwell0_mean - self._dwell0_min if self.model.p.P1 > 0 else 0.0
        d0 = self._dwell0_min + self._rng.exponential(max(extra, 1e-12), position.shape)
        return np.maximum(1, np.round(np.where(position == 1, d1, d0) / self.dt)).astype(int)

    def reset(self, rng: np.random.Generator, n_replicas: int) -> None:
        self.close()
        rng_switch, rng_noise = rng.spawn(2)
        self._rng = rng_switch
        P1 = self.model.p.P1
        if self._switch_mode == "random":
            self.position = (rng_switch.random(n_replicas) < P1).astype(int) if P1 > 0 else np.zeros(n_replicas, int)
        else:
            self.position = np.full(n_replicas, int(self._switch_mode))
        self._left = self._draw_dwell(self.position) if (self._switch_mode == "random" and P1 > 0) else None
        self._noise = NoiseStream(rng_noise, (n_replicas,)) if self._remnant else None
        n_in = self._PhiT.shape[0]
        self.x = np.zeros((n_replicas, n_in))
        self._prev = np.zeros(n_replicas)
        self._rates = np.zeros((self._d1 + 1, n_replicas))
        self._switched = np.zeros((self._d0 + 1, n_replicas))
        self._rem = np.zeros(n_replicas)
        self._var = np.full(n_replicas, self._var0)
        self.time_in_1 = np.zeros(n_replicas)
        self._k = 0

    def close(self) -> None:
        """Stop the noise worker (the loop calls this when a run ends)."""
        if self._noise is not None:
            self._noise.close()

    def step(self, displays: np.ndarray) -> np.ndarray:
        p, k = self.model.p, self._k
        e = p.display_gain * displays[:, 0]
        rate = (e - self._prev) / self.dt if k else np.zeros_like(e)
        self._prev = e
        self._rates[k % (self._d1 + 1)] = rate
        delayed_rate = self._rates[(k - self._d1) % (self._d1 + 1)]
        if self._left is not None:
            self._left -= 1
            flip = self._left <= 0
            if flip.any():
                self.position = np.where(flip, 1 - self.position, self.position)
                self._left = np.where(flip, self._draw_dwell(self.position), self._left)
        self.time_in_1 += self.position
        signal = np.where(self.position == 1, p.K_edot * delayed_rate, p.K_e * e)
        self._switched[k % (self._d0 + 1)] = signal
        u_c = self._switched[(k - self._d0) % (self._d0 + 1)]
        out = self.x @ self._CT
        self.x = self.x @ self._PhiT + u_c[:, None] * self._GT
        if self._noise is not None:
            self._var += self._alpha * (e * e - self._var)
            out = out[:, 0] + self._rem
            self._rem = self._rem_phi * self._rem + np.sqrt(self._rem_scale * self._var) * self._noise.next()
        else:
            out = out[:, 0]
        self._k += 1
        return out[:, None]
