"""The one fixed-rate loop: vehicle, disturbance, displays and pilot on a replica batch.

Every block has ``reset(rng, n_replicas)`` and ``step(...)`` and keeps its state as
arrays shaped (n_replicas, n). Per tick k (t_k = k dt):

1. d_k  : disturbance states at t_k (the reticle filter)
2. y_k  : displays = C_v x_k + C_d d_k + D u_{k-1}  (sampled before the pilot acts, so a
          display with feedthrough sees the control held since the last tick)
3. u_k  : pilot.step(y_k), held constant over [t_k, t_{k+1}) (zero-order hold)
4. sinks: signals_k = [all outputs at (x_k, d_k, u_k), u_k] to the log and the scores
          (only the columns some sink reads are computed)
5. x_{k+1} = Phi x_k + G u_k (exact ZOH), d_{k+1} = disturbance.step()

Headless runs go as fast as possible; real-time runs wait for each tick's wall-clock
deadline t0 + k dt and record how late every tick started. Ctrl-C (SIGINT) ends the run
after the current tick, so logs are always finalised at a tick boundary.
"""

from __future__ import annotations

import signal
import threading
import time
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .errors import SimulationError
from .task import Task
from .vehicles import LinearVehicle

#: any signal beyond this magnitude means the closed loop has diverged
DIVERGENCE_LIMIT = 1e6


class Pilot(Protocol):
    name: str
    #: the vehicle outputs the pilot perceives, in the order `step` receives them
    displays: tuple[str, ...]

    def reset(self, rng: np.random.Generator, n_replicas: int) -> None: ...

    def step(self, displays: np.ndarray) -> np.ndarray:
        """Displays (n_replicas, n_displays) at t_k -> controls (n_replicas, n_controls)."""
        ...


class Sink(Protocol):
    #: the signal columns (indices into `Task.signal_names`) the sink reads, or None for all
    columns: tuple[int, ...] | None

    def record(self, k: int, values: np.ndarray) -> None:
        """values: (n_replicas, len(columns)) at tick k, in `columns` order (all signals if None)."""
        ...


@dataclass(frozen=True)
class Timing:
    """Real-time pacing: lateness of each tick's start behind its wall-clock deadline."""

    dt_s: float
    lateness_s: np.ndarray

    @property
    def overruns(self) -> int:
        """Ticks that started a whole period or more late (their slot was missed)."""
        return int(np.sum(self.lateness_s >= self.dt_s))

    def summary(self) -> str:
        lat = self.lateness_s * 1e3
        if lat.size == 0:
            return "real time: no ticks"
        return (
            f"real time: {lat.size} ticks, lateness mean {lat.mean():.3f} ms, "
            f"p99 {np.percentile(lat, 99):.3f} ms, max {lat.max():.3f} ms, "
            f"overruns {self.overruns} (>= {self.dt_s * 1e3:g} ms late)"
        )


@dataclass(frozen=True)
class RunResult:
    status: str  # "completed" or "interrupted"
    n_ticks: int
    n_replicas: int
    dt_s: float
    timing: Timing | None

    @property
    def time_s(self) -> float:
        return self.n_ticks * self.dt_s


class Loop:
    """A linear vehicle with a separable disturbance filter, closed by a pilot."""

    def __init__(self, task: Task, pilot: Pilot):
        self.task = task
        self.pilot = pilot
        m = task.aircraft.model
        iv, idist = task.vehicle_index, task.disturbance_index
        self.dt = task.dt_s
        self.vehicle = LinearVehicle(m.A[np.ix_(iv, iv)], m.B[iv], self.dt)
        self.disturbance = task.make_disturbance()
        disp = m.output_index(list(pilot.displays), "display of the pilot")
        self._disp = (m.C[np.ix_(disp, iv)].T.copy(), m.C[np.ix_(disp, idist)].T.copy(), m.D[disp].T.copy())
        n_u = len(m.inputs)
        self._sig = (
            np.hstack([m.C[:, iv].T, np.zeros((len(iv), n_u))]),
            np.hstack([m.C[:, idist].T, np.zeros((len(idist), n_u))]),
            np.hstack([m.D.T, np.eye(n_u)]),
        )
        self._control_index = np.array(m.input_index(list(task.controls)))
        self.n_inputs = n_u
        self._stop = False

    def request_stop(self) -> None:
        """Ask the loop to end after the current tick (what Ctrl-C does)."""
        self._stop = True

    def run(
        self,
        *,
        n_replicas: int,
        seed: int | np.random.SeedSequence,
        duration_s: float,
        realtime: bool = False,
        sinks: tuple[Sink, ...] = (),
    ) -> RunResult:
        if n_replicas < 1:
            raise SimulationError(f"replicas must be >= 1, got {n_replicas}")
        if not duration_s > 0 or not np.isfinite(duration_s):
            raise SimulationError(f"duration must be a positive number of seconds, got {duration_s}")
        n_ticks = int(round(duration_s / self.dt))
        rng_disturbance, rng_pilot = np.random.default_rng(seed).spawn(2)
        self.vehicle.reset(None, n_replicas)
        d = self.disturbance.reset(rng_disturbance, n_replicas)
        self.pilot.reset(rng_pilot, n_replicas)
        u = np.zeros((n_replicas, self.n_inputs))
        Cv, Cd, Du = self._disp
        Sv, Sd, Su = self._sig
        groups: dict[tuple[int, ...] | None, list] = {}
        for sink in sinks:
            groups.setdefault(sink.columns, []).append(sink)
        plans = [
            (tuple(M if cols is None else M[:, list(cols)].copy() for M in self._sig), members)
            for cols, members in groups.items()
        ]
        check_every = max(1, int(round(1.0 / self.dt)))
        lateness = np.zeros(n_ticks) if realtime else None
        self._stop = False
        previous_handler = None
        if threading.current_thread() is threading.main_thread():
            previous_handler = signal.signal(signal.SIGINT, lambda *_: self.request_stop())
        k = 0
        try:
            t0 = time.perf_counter()
            while k < n_ticks and not self._stop:
                if realtime:
                    deadline = t0 + k * self.dt
                    wait = deadline - time.perf_counter()
                    if wait > 0:
                        time.sleep(wait)
                    lateness[k] = time.perf_counter() - deadline
                x = self.vehicle.x
                y = x @ Cv + d @ Cd + u @ Du
                u = np.zeros_like(u)
                u[:, self._control_index] = self.pilot.step(y)
                if k % check_every == 0:
                    self._check(x @ Sv + d @ Sd + u @ Su, k)
                for (Pv, Pd, Pu), members in plans:
                    values = x @ Pv + d @ Pd + u @ Pu
                    for sink in members:
                        sink.record(k, values)
                self.vehicle.step(u)
                d = self.disturbance.step()
                k += 1
        finally:
            if previous_handler is not None:
                signal.signal(signal.SIGINT, previous_handler)
            for block in (self.disturbance, self.pilot):  # stop blocks' noise workers
                close = getattr(block, "close", None)
                if close is not None:
                    close()
        timing = Timing(self.dt, lateness[:k]) if realtime else None
        status = "completed" if k == n_ticks else "interrupted"
        return RunResult(status, k, n_replicas, self.dt, timing)

    def _check(self, signals: np.ndarray, k: int) -> None:
        bad = ~np.isfinite(signals) | (np.abs(signals) > DIVERGENCE_LIMIT)
        if bad.any():
            rep, col = np.argwhere(bad)[0]
            name = self.task.signal_names[col]
            raise SimulationError(
                f"signal {name!r} of replica {rep} diverged at t = {k * self.dt:.2f} s "
                f"(value {signals[rep, col]:.3g}): the closed loop is unstable"
            )


class MemoryRecorder:
    """Keeps every signal of every tick: array (n_ticks, n_replicas, n_signals)."""

    columns = None

    def __init__(self) -> None:
        self.frames: list[np.ndarray] = []

    def record(self, k: int, signals: np.ndarray) -> None:
        self.frames.append(signals.copy())

    def array(self) -> np.ndarray:
        return np.stack(self.frames)
