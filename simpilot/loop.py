"""The one fixed-rate loop: a vehicle, a disturbance and a pilot on a batch of replicas (headless,
batch or real time), the task's signals to the sinks.

The loop sees blocks (`blocks`) and a signal map (`signals`), never a task file or a matrix. Per
tick k (t_k = k dt):

1. w_k  : the disturbance's outputs at t_k (the reticle; gusts, the vehicle's exogenous inputs)
2. y_k  : the pilot's displays from the vehicle's outputs with the controls held since the last
          tick (a display with feedthrough sees u_{k-1}) and the disturbance's outputs
3. u_k  : pilot.step(displays), held constant over [t_k, t_{k+1}) (zero-order hold)
4. sinks: the signals they read at (x_k, w_k, u_k) (only what some sink reads is computed)
5. the vehicle advances over the tick with u_k and w_k held, the disturbance to t_{k+1}

Headless runs go as fast as possible; real-time runs wait for each tick's wall-clock deadline
t0 + k dt and record how late every tick started. A real-time run asks the OS for real-time scheduling
of the loop's thread (SCHED_FIFO, `REALTIME_PRIORITY`) where it is permitted (root, CAP_SYS_NICE or an
rtprio limit), so that other processes cannot delay its wake-ups (on this 2-core machine with both
cores busy elsewhere: p99 lateness 0.36 ms against 4.4 ms without), draws its noises on its own
thread (a worker thread holding the GIL would delay them), and freezes the heap it starts with out of
Python's garbage collector (a full collection of the ~90,000 objects of a JSBSim run takes 25 ms: a
missed tick), so that collections during the run see only what it allocates. Every simulated second
the displays, controls and sink signals are checked for divergence (and `progress(k, lateness so far)`
is told). Ctrl-C (SIGINT) or SIGTERM ends the run after the current tick, so logs are always finalised
at a tick boundary. BLAS runs on one thread: the loop's products are small, and a second thread only
adds contention.

The generic loop above is the reference. A headless run whose blocks are all linear is fused instead
(`fused`: one product per tick, the same numbers to rounding from the same random draws) when the
vehicle gives its exact discrete map, the disturbance its outputs over a span of ticks, the pilot its
`discrete_system()` (`blocks`), the displays and the sink signals are linear combinations (a root sum
of squares is not), and the batch is small enough to pay (`FusedSystem.pays`: in a large batch the
block-by-block products are the faster); `fused` is then the system the run stepped, else None. A
fused run steps spans of ticks: its checks and `progress` come every simulated second as here, a
sink taking blocks (`Sink.record_block`) gets a span at once, and a stop request (Ctrl-C, SIGTERM,
`request_stop`) ends it at the next whole simulated second at the latest (after the tick, when a sink
takes ticks one by one); its sinks always see whole ticks. Batches of their own seeds (a Monte Carlo's chunks)
can be flown side by side as one fused batch (`Loop.run_together`), each with its own run's draws: a tick's
products then cover all their replicas at once, which is faster than a run per batch (the hover OCM's chunks of
50, condition 12: 1.44 us per replica-tick two side by side, 1.67 us one after the other).

A headless run whose vehicle has no exact discrete map (JSBSim's; a linear vehicle with forcings of its own) but
whose pilot, disturbance and plans would fuse is flown around the vehicle instead (`fused.AroundSystem`: the
pilot and its displays one gather and one product per tick, the sink signals another product, the vehicle stepped
as it is; the same numbers to rounding, ticks, checks, progress and stops as here) where its products pay against
the calls of the blocks they replace (`AroundSystem.pays`: at one replica, the JSBSim A-4's OCM 1.30x faster);
`around` is then that system.
"""

from __future__ import annotations

import contextlib
import copy
import gc
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass
from typing import Callable, Iterator, Sequence

import numpy as np

from . import noise
from .blocks import Disturbance, Pilot, Sink, Stream, Vehicle, check_divergence
from .errors import ConfigError, SimulationError
from .fused import GENERIC_CALLS_AT_LEAST, AroundSystem, FusedSystem, calls_per_tick, fuse, fuse_around
from .signals import SignalMap, column_index

#: the signals that end a run at a tick boundary instead of killing it
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: False in a batch's worker processes, whose parent handles the signals and ends them
HANDLE_SIGNALS = True


@contextlib.contextmanager
def stopping_on_signals(loop: "Loop") -> Iterator[list[int]]:
    """While open, SIGINT and SIGTERM ask `loop` to stop after its current tick, and are listed (in the
    list it yields) instead of raising: a run held open from its log's reservation to its
    finalisation cannot be cut by a second signal. In the main thread only, and not in a batch's
    worker processes."""
    arrived: list[int] = []
    if not HANDLE_SIGNALS or threading.current_thread() is not threading.main_thread():
        yield arrived
        return

    def stop(signum, _frame) -> None:
        arrived.append(signum)
        loop.request_stop(signum)

    previous = {sig: signal.signal(sig, stop) for sig in STOP_SIGNALS}
    try:
        yield arrived
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


#: the SCHED_FIFO priority of a real-time loop (1-99; above every normal process, below the kernel's own)
REALTIME_PRIORITY = 10
#: a real-time run that starts tick PACE_TICKS more than PACE_LATE_TICKS ticks late cannot keep pace: it is
#: stopped (a loop paced at SCHED_FIFO that never sleeps also starves the machine)
PACE_TICKS, PACE_LATE_TICKS = 20, 10


@contextlib.contextmanager
def realtime_scheduling() -> Iterator[str]:
    """While open, the calling thread under SCHED_FIFO where the OS permits it; yields the scheduling used."""
    if not hasattr(os, "sched_setscheduler"):
        yield "normal scheduling (no real-time scheduling on this OS)"
        return
    policy, param = os.sched_getscheduler(0), os.sched_getparam(0)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(REALTIME_PRIORITY))
    except PermissionError:
        yield "normal scheduling (real-time priority not permitted: see docs/guide/person.md, 'Real time')"
        return
    try:
        yield f"SCHED_FIFO priority {REALTIME_PRIORITY}"
    finally:
        os.sched_setscheduler(0, policy, param)


@contextlib.contextmanager
def frozen_heap() -> Iterator[None]:
    """While open, the objects alive when it opened are out of the garbage collector's generations."""
    gc.collect()
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()


@dataclass(frozen=True)
class Timing:
    """Real-time pacing: lateness of each tick's start behind its wall-clock deadline."""

    dt_s: float
    lateness_s: np.ndarray
    scheduling: str = ""  # what the OS granted the loop (`realtime_scheduling`)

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
            f"overruns {self.overruns} (>= {self.dt_s * 1e3:g} ms late){'; ' + self.scheduling if self.scheduling else ''}"
        )


@dataclass(frozen=True)
class RunResult:
    status: str  # "completed" or "interrupted"
    n_ticks: int
    n_replicas: int
    dt_s: float
    timing: Timing | None
    stopped_by: int | None = None  # the signal that interrupted the run (SIGINT, SIGTERM), if any

    @property
    def time_s(self) -> float:
        return self.n_ticks * self.dt_s


def _reads(sinks: tuple[Sink, ...]) -> tuple:
    """What each of `sinks` reads, in order (None: every signal)."""
    return tuple(None if s.signals is None else tuple(s.signals) for s in sinks)


def _unspawned(seed: int | np.random.SeedSequence) -> int | np.random.SeedSequence:
    """The seed as given, a SeedSequence copied without its children (spawning counts them on the
    object, so the same SeedSequence passed twice would otherwise give two different runs)."""
    if isinstance(seed, np.random.SeedSequence):
        return np.random.SeedSequence(seed.entropy, spawn_key=seed.spawn_key, pool_size=seed.pool_size)
    return seed


class Loop:
    """A vehicle and a disturbance closed by a pilot, the signals named by `signals`."""

    def __init__(self, vehicle: Vehicle, disturbance: Disturbance, pilot: Pilot, signals: SignalMap, dt_s: float):
        self.vehicle, self.disturbance, self.pilot, self.signals, self.dt = vehicle, disturbance, pilot, signals, dt_s
        self._check_every = max(1, int(round(1.0 / dt_s)))  # ticks a second: the checks' and `progress`'s period
        inputs = [s.name for s in vehicle.input_signals]
        bad = [c for c in pilot.controls if c not in inputs]
        if bad:
            raise ConfigError(f"pilot {pilot.name!r} flies {bad}, which are not inputs of the vehicle ({', '.join(inputs)})")
        self._drives_all = tuple(pilot.controls) == tuple(inputs)
        self._control_cols = column_index([inputs.index(c) for c in pilot.controls])
        self._exogenous = [s.name for s in vehicle.exogenous_signals]
        outputs = [s.name for s in disturbance.output_signals]
        missing = [w for w in self._exogenous if w not in outputs]
        if missing:
            raise ConfigError(f"the vehicle's exogenous inputs {missing} are not outputs of the disturbance")
        signals.check(pilot.displays, "display")
        self._stop = False
        self._stopped_by: int | None = None
        #: the fused system the last run stepped (`fused`), or None when it ran tick by tick
        self.fused: FusedSystem | None = None
        self._fusions: dict[tuple, FusedSystem | None] = {}
        self._generic_calls: dict[tuple, int] = {}  # the Python calls of a generic tick (`fused.calls_per_tick`)
        #: the system the last run stepped around its vehicle (`fused.AroundSystem`), or None
        self.around: AroundSystem | None = None
        self._arounds: dict[tuple, AroundSystem | None] = {}
        self._replaced_calls: dict[tuple, int] = {}  # the calls of the blocks' part of a generic tick

    def request_stop(self, signum: int | None = None) -> None:
        """Ask the loop to end after the current tick, a fused run at the next whole simulated second (what
        Ctrl-C and SIGTERM do)."""
        self._stop = True
        self._stopped_by = signum

    def run(self, *, n_replicas: int, seed: int | np.random.SeedSequence, duration_s: float,
            realtime: bool = False, sinks: tuple[Sink, ...] = (),
            progress: Callable[[int, np.ndarray | None], None] | None = None) -> RunResult:
        """One run of `n_replicas` over `duration_s`, stopped early by Ctrl-C or `request_stop()` at a tick
        boundary ("interrupted"; module docstring). The vehicle, disturbance and pilot are closed at its end
        (a later run resets them again); the sinks are left open for their owner."""
        return self._batches([(n_replicas, seed, sinks)], duration_s, realtime, progress)[0]

    def run_together(self, batches: Sequence[tuple[int, int | np.random.SeedSequence, tuple[Sink, ...]]], *,
                     duration_s: float, progress: Callable[[int, np.ndarray | None], None] | None = None
                     ) -> list[RunResult]:
        """Headless runs of `run`, one per batch (n_replicas, seed, sinks), over the same `duration_s`: flown side by
        side as one fused batch when the fused loop pays for the largest of them alone and their sinks read the same
        signals, else one after another. Side by side, each batch's disturbance and pilot are copies of the loop's
        reset from its own seed, so every replica's draws are those of its batch's `run`, and its numbers are that
        run's to rounding (a product's sums are grouped by the width of the batch it multiplies); a stop ends them
        together, and `progress` sees the ticks of the batch flown."""
        return self._batches(list(batches), duration_s, False, progress)

    def _batches(self, batches, duration_s, realtime, progress) -> list[RunResult]:
        """`run` and `run_together`: every batch checked, then flown."""
        for n_replicas, _, _ in batches:
            self._check_batch(n_replicas, duration_s, realtime)
        from .resources import one_blas_thread  # (resources imports this module)

        with contextlib.ExitStack() as stack:
            stack.enter_context(one_blas_thread())
            stack.enter_context(stopping_on_signals(self))
            scheduling = ""
            if realtime:
                stack.enter_context(noise.drawn_inline())
                stack.enter_context(frozen_heap())
                scheduling = stack.enter_context(realtime_scheduling())
            return self._run(batches, duration_s, realtime, progress, scheduling)

    def _check_batch(self, n_replicas: int, duration_s: float, realtime: bool) -> None:
        """One SimulationError for a batch this loop cannot fly."""
        if n_replicas < 1:
            raise SimulationError(f"replicas must be >= 1, got {n_replicas}")
        if not duration_s > 0 or not np.isfinite(duration_s):
            raise SimulationError(f"duration must be a positive number of seconds, got {duration_s}")
        if round(duration_s / self.dt) < 1:
            raise SimulationError(f"a duration of {duration_s:g} s is shorter than one tick ({self.dt:g} s)")
        needs = self.pilot.needs
        if needs.realtime and not realtime:
            raise SimulationError(f"pilot {self.pilot.name!r} flies only in real time")
        if needs.max_replicas is not None and n_replicas > needs.max_replicas:
            raise SimulationError(f"pilot {self.pilot.name!r} flies at most {needs.max_replicas} replica(s) at once")

    def _plans(self, sinks: tuple[Sink, ...]):
        """Display and sink plans, bound to the outputs the vehicle and the disturbance are asked for."""
        signals = self.signals
        if any(s.signals is None for s in sinks):
            sink_names = signals.names
        else:
            wanted = {n for s in sinks for n in signals.check(s.signals, "sink signal")}
            sink_names = tuple(n for n in signals.names if n in wanted)
        displays = signals.plan(self.pilot.displays)
        recorded = signals.plan(sink_names) if sinks else None
        plans = [p for p in (displays, recorded) if p is not None]
        vehicle_out = tuple(dict.fromkeys(n for p in plans for n in p.vehicle_outputs))  # in order of first use
        disturbance_out = tuple(dict.fromkeys([*self._exogenous, *(n for p in plans for n in p.disturbance_outputs)]))
        self.vehicle.observe(vehicle_out)
        self.disturbance.observe(disturbance_out)
        for p in plans:
            p.bind(vehicle_out, disturbance_out)
        exogenous = column_index([disturbance_out.index(w) for w in self._exogenous])
        sink_cols = [None if s.signals is None or tuple(s.signals) == sink_names
                     else column_index([sink_names.index(n) for n in s.signals]) for s in sinks]
        return displays, recorded, sink_names, len(disturbance_out), exogenous, sink_cols

    def _run(self, batches, duration_s, realtime, progress, scheduling) -> list[RunResult]:
        """The batches (`run_together`; one for `run`) flown: fused side by side, or one after another."""
        n_ticks = int(round(duration_s / self.dt))
        vehicle, disturbance, pilot = self.vehicle, self.disturbance, self.pilot
        sinks = batches[0][2]
        displays_plan, sinks_plan, sink_names, n_disturbance, exogenous, sink_cols = self._plans(sinks)
        key = (sink_names, sinks_plan is not None)  # the blocks are built once: their fusion depends on what is read
        if not realtime and key not in self._fusions:
            self._fusions[key] = fuse(vehicle, disturbance, pilot, displays_plan, sinks_plan,
                                      tuple(s.name for s in vehicle.input_signals), n_disturbance, exogenous, self.dt)
        fusion = None if realtime else self._fusions[key]
        largest = max(n for n, _, _ in batches)
        uncounted = fusion is not None and key not in self._generic_calls
        if uncounted and not fusion.pays(largest, GENERIC_CALLS_AT_LEAST):  # else it pays whatever the count
            self._generic_calls[key] = calls_per_tick(
                lambda n: self._counted_ticks(n, displays_plan, sinks_plan, sink_names, exogenous))
        generic_calls = self._generic_calls.get(key, GENERIC_CALLS_AT_LEAST)
        self.fused = fusion if fusion is not None and fusion.pays(largest, generic_calls) else None
        self.around = None if realtime or fusion is not None or len(batches) > 1 else self._around_for(
            key, largest, displays_plan, sinks_plan)
        if len(batches) > 1 and (self.fused is None or any(_reads(b[2]) != _reads(sinks) for b in batches)):
            results = []
            for batch in batches:  # after one is stopped, the others end before their first tick
                if results and results[-1].status == "interrupted":
                    self.request_stop(results[-1].stopped_by)
                results += self._run([batch], duration_s, realtime, progress, scheduling)
            return results
        # side by side, every batch after the first flies copies of the disturbance and the pilot, which draw its noises
        copies = [(disturbance, pilot)] + [copy.deepcopy((disturbance, pilot)) for _ in batches[1:]]
        # each batch's (disturbance, pilot, vehicle) generators: the first two children are the disturbance's and the
        # pilot's streams of earlier versions; the vehicle is reset once, by the first batch's
        generators = [np.random.default_rng(_unspawned(seed)).spawn(3) for _, seed, _ in batches]
        lateness = np.zeros(n_ticks) if realtime else None
        units = self.signals.units
        try:
            vehicle.reset(generators[0][2], sum(n for n, _, _ in batches))
            records, at = [], 0
            for (n, _, batch_sinks), (d, p), (rng_disturbance, rng_pilot, _) in zip(batches, copies, generators):
                d.reset(rng_disturbance, n)
                p.reset(rng_pilot, n)
                for sink, cols in zip(batch_sinks, sink_cols):
                    names = sink_names if sink.signals is None else tuple(sink.signals)
                    sink.start(Stream(names, tuple(units[name] for name in names), n, self.dt))
                    records.append((sink, cols, slice(at, at + n) if len(batches) > 1 else slice(None)))
                at += n
            if self.around is not None:
                k = self._around(n_ticks, at, displays_plan, sink_names, exogenous,
                                 [(sink, cols) for sink, cols, _ in records], progress)
            elif self.fused is None:
                k = self._ticks(n_ticks, at, displays_plan, sinks_plan, sink_names, exogenous,
                                [(sink, cols) for sink, cols, _ in records], progress, lateness)
            else:
                k = self._spans(n_ticks, at, sinks_plan is not None, sink_names, records, progress, copies)
        finally:  # a stop is consumed by the run it ends (asked for before it, it ends it before its first tick)
            stopped_by, self._stop, self._stopped_by = self._stopped_by, False, None
            for block in (vehicle, *(b for blocks in copies for b in blocks)):
                block.close()
        timing = Timing(self.dt, lateness[:k], scheduling) if realtime else None
        status = "completed" if k == n_ticks else "interrupted"
        return [RunResult(status, k, n, self.dt, timing, None if k == n_ticks else stopped_by) for n, _, _ in batches]

    def _around_for(self, key, n_replicas, displays_plan, sinks_plan) -> AroundSystem | None:
        """The system around the vehicle (`fused.fuse_around`) when it pays for n_replicas, else None."""
        if key not in self._arounds:
            self._arounds[key] = fuse_around(self.vehicle, self.disturbance, self.pilot, displays_plan, sinks_plan,
                                             tuple(s.name for s in self.vehicle.input_signals), self.dt)
        around = self._arounds[key]
        if around is None or not around.pays(n_replicas, sys.maxsize):  # not even against any count of calls
            return None
        if key not in self._replaced_calls:
            n_outputs = around.rows["y"].stop - around.rows["y"].start
            self._replaced_calls[key] = calls_per_tick(
                lambda n: self._replaced_ticks(n, displays_plan, sinks_plan, n_outputs))
        return around if around.pays(n_replicas, self._replaced_calls[key]) else None

    def _replaced_ticks(self, n_ticks, displays_plan, sinks_plan, n_outputs) -> None:
        """n_ticks of the blocks' part of a generic tick, which a run around the vehicle replaces (the disturbance's
        outputs and advance, the plans, the pilot's step), at one replica from the blocks reset by a generator of its
        own and the vehicle's outputs at zero: what `fused.calls_per_tick` counts (the run resets them again)."""
        self._reset_alone(self.disturbance, self.pilot)
        y, u = np.zeros((1, n_outputs)), np.zeros((1, len(self.vehicle.input_signals)))
        for _ in range(n_ticks):
            forcing = self.disturbance.outputs()
            self.pilot.step(displays_plan.evaluate(y, forcing, u))
            if sinks_plan is not None:
                sinks_plan.evaluate(y, forcing, u)
            self.disturbance.advance()

    @staticmethod
    def _reset_alone(*blocks) -> None:
        """`blocks` reset at one replica by a generator of their own, for a count of their calls."""
        rng = np.random.default_rng(0)
        for block in blocks:
            block.reset(rng, 1)

    def _counted_ticks(self, n_ticks, displays_plan, sinks_plan, sink_names, exogenous) -> None:
        """n_ticks of the generic loop at one replica from the blocks reset by a generator of its own, no sink fed: what
        `fused.calls_per_tick` counts (the run proper resets the blocks again)."""
        self._reset_alone(self.vehicle, self.disturbance, self.pilot)
        self._ticks(n_ticks, 1, displays_plan, sinks_plan, sink_names, exogenous, [], None, None)

    def _ticks(self, n_ticks, n_replicas, displays_plan, sinks_plan, sink_names, exogenous, records, progress,
               lateness) -> int:
        """The generic loop, tick by tick (module docstring); returns the ticks run."""
        vehicle, disturbance, pilot = self.vehicle, self.disturbance, self.pilot
        n_inputs = len(vehicle.input_signals)
        u = np.zeros((n_replicas, n_inputs))
        held = u if self._drives_all else np.zeros((n_replicas, n_inputs))
        no_exogenous = np.zeros((n_replicas, 0))
        check_every = self._check_every
        realtime = lateness is not None
        # the hot loop: bound methods and flags in locals
        disturbance_outputs, vehicle_outputs = disturbance.outputs, vehicle.outputs
        shown_of, step = displays_plan.evaluate, pilot.step
        recorded_of = None if sinks_plan is None else sinks_plan.evaluate
        records = [(sink.record, cols) for sink, cols in records]
        advance_vehicle, advance_disturbance = vehicle.advance, disturbance.advance
        has_exogenous, drives_all, control_cols = bool(self._exogenous), self._drives_all, self._control_cols
        k = 0
        t0 = time.perf_counter()
        while k < n_ticks and not self._stop:
            if realtime:
                deadline = t0 + k * self.dt
                wait = deadline - time.perf_counter()
                if wait > 0:
                    time.sleep(wait)
                lateness[k] = time.perf_counter() - deadline
                if k == PACE_TICKS and lateness[k] > PACE_LATE_TICKS * self.dt:
                    work = (time.perf_counter() - t0) / k
                    raise SimulationError(
                        f"cannot keep real time: {n_replicas:,} replica(s) take {work * 1e3:.1f} ms per tick "
                        f"against the {self.dt * 1e3:g} ms tick (measured over the first {k} ticks); run "
                        "fewer replicas, or without real-time pacing")
            forcing = disturbance_outputs()
            w = forcing[:, exogenous] if has_exogenous else no_exogenous
            shown = shown_of(vehicle_outputs(u, w), forcing, u)
            controls = step(shown)
            if drives_all:
                u = controls
            else:
                held[:, control_cols] = controls
                u = held
            checking = k % check_every == 0
            if checking:
                self._checked(k, shown, controls, progress, lateness)
            if recorded_of is not None:
                values = recorded_of(vehicle_outputs(u, w), forcing, u)
                if checking:
                    check_divergence(values, sink_names, k * self.dt)
                for record, cols in records:
                    record(k, values if cols is None else values[:, cols])
            advance_vehicle(u, w)
            advance_disturbance()
            k += 1
        return k

    def _checked(self, k, shown, controls, progress, lateness) -> None:
        """What a tick-by-tick run does every simulated second, at tick k: its displays and controls checked for
        divergence, `progress` told (with the lateness so far in real time)."""
        check_divergence(shown, self.pilot.displays, k * self.dt, "display")
        check_divergence(controls, self.pilot.controls, k * self.dt, "control")
        if progress is not None:
            progress(k, None if lateness is None else lateness[:k])

    def _around(self, n_ticks, n_replicas, displays_plan, sink_names, exogenous, records, progress) -> int:
        """The run around the vehicle (`fused.AroundSystem`), tick by tick as the generic loop, with its checks,
        progress and stops; the disturbance's outputs and the pilot's noises come a simulated second at a time, and
        when every sink takes blocks (`Sink.record_block`) they get the sink signals a second at a time too (and
        the ticks run before a stop or an error). Returns the ticks run."""
        around, vehicle, disturbance, pilot = self.around, self.vehicle, self.disturbance, self.pilot
        rows, step, S, check_every = around.rows, around.step, around.sink_matrix, self._check_every
        rows_state, rows_u, rows_y, rows_e, rows_n = (rows[name] for name in ("state", "u", "y", "e", "n"))
        R = np.zeros((check_every + 1, rows["one"].stop, n_replicas))  # a second's records [x_p; u; y; e; n; 1]
        R[:, rows["one"]] = 1.0
        held = np.zeros((n_replicas, len(vehicle.input_signals)))
        no_exogenous, has_exogenous, control_cols = np.zeros((n_replicas, 0)), bool(self._exogenous), self._control_cols
        m, n_y = rows_u.stop - rows_u.start, rows_y.stop - rows_y.start
        # a second's [u; y'; e] of the sinks' signals
        operands = None if S is None else np.zeros((check_every, S.shape[1], n_replicas))
        blocks = operands is not None and all(hasattr(sink, "record_block") for sink, _ in records)
        outputs, advance = vehicle.outputs, vehicle.advance
        sinks, records = records, [(sink.record, cols) for sink, cols in records]

        def signals(ticks: slice) -> np.ndarray:
            """The sinks' signals at a span's ticks (n_ticks, n_replicas, n_signals), from the records."""
            operand = operands[ticks]
            operand[:, :m] = R[ticks.start + 1:ticks.stop + 1, rows_u]
            operand[:, m + n_y:] = R[ticks, rows_e]
            return np.matmul(S, operand).transpose(0, 2, 1)

        def flush() -> None:
            """The sinks given the span's ticks run since they were last given any, when they take blocks."""
            nonlocal recorded
            ticks = k - recorded
            if blocks and ticks:
                values, recorded = signals(slice(0, ticks)), k
                for sink, cols in sinks:
                    sink.record_block(k - ticks, values if cols is None else values[:, :, cols])

        k = j = span = recorded = 0
        try:
            while k < n_ticks and not self._stop:
                if j == span:  # the next simulated second's disturbance outputs and noises
                    flush()
                    R[0, rows_state] = R[span, rows_state]
                    span, j = min(check_every, n_ticks - k), 0
                    R[:span, rows_e] = disturbance.outputs_over(span).transpose(0, 2, 1)
                    if around.noise_inputs:
                        R[:span, rows_n] = pilot.noises(span).transpose(0, 2, 1)
                record, after = R[j], R[j + 1]
                w = record[rows_e].T[:, exogenous] if has_exogenous else no_exogenous
                y = outputs(held, w)
                record[rows_y] = y.T
                checking = j == 0
                if checking:
                    shown = displays_plan.evaluate(y, record[rows_e].T, held)
                step(record, after)
                controls = after[rows_u].T
                held[:, control_cols] = controls
                if checking:
                    self._checked(k, shown, controls, progress, None)
                if operands is not None:
                    operands[j, m:m + n_y] = outputs(held, w).T
                    if checking or not blocks:
                        values = signals(slice(j, j + 1))[0]
                        if checking:
                            check_divergence(values, sink_names, k * self.dt)
                        if not blocks:
                            for sink_record, cols in records:
                                sink_record(k, values if cols is None else values[:, cols])
                advance(held, w)
                k, j = k + 1, j + 1
        finally:
            flush()
        return k

    def _spans(self, n_ticks, n_replicas, recording, sink_names, records, progress, copies) -> int:
        """The fused run (`fused`), span by span, checked as the generic loop checks every simulated second; its
        sinks get each span as one block when all of them take blocks (`Sink.record_block`), and a stop ends
        the run at a whole simulated second, else tick by tick with a stop ending it after the tick. The span's
        disturbance outputs and noises are those of each (disturbance, pilot) of `copies`, their batches side by
        side; a sink gets its batch's replicas. Returns the ticks the sinks were given."""
        fused, vehicle, pilot = self.fused, self.vehicle, self.pilot
        check_every = self._check_every
        span = fused.span_ticks(n_replicas, check_every)
        fused.reset(n_replicas, span)

        def side_by_side(parts: list[np.ndarray]) -> np.ndarray:
            return parts[0] if len(parts) == 1 else np.concatenate(parts, axis=1)

        blocks = all(hasattr(sink, "record_block") for sink, _, _ in records)
        k = 0
        while k < n_ticks and not (self._stop and (k % check_every == 0 or not blocks)):
            n = min(span, check_every - k % check_every, n_ticks - k)
            if progress is not None and k % check_every == 0:  # told before the span: k ticks are done
                progress(k, None)
            fused.step(side_by_side([d.outputs_over(n) for d, _ in copies]),
                       side_by_side([p.noises(n) for _, p in copies]) if fused.noise_inputs else None)
            values = fused.signals()
            if k % check_every == 0:
                shown, controls = fused.first_tick()
                check_divergence(shown, pilot.displays, k * self.dt, "display")
                check_divergence(controls, pilot.controls, k * self.dt, "control")
                if recording:
                    check_divergence(values[0], sink_names, k * self.dt)
            if blocks:
                for sink, cols, replicas in records:
                    sink.record_block(k, values[:, replicas] if cols is None else values[:, replicas, cols])
                k += n
            else:
                for tick in values:
                    for sink, cols, replicas in records:
                        sink.record(k, tick[replicas] if cols is None else tick[replicas, cols])
                    k += 1
                    if self._stop:
                        break
            if k % check_every == 0:
                vehicle.check_state(fused.vehicle_state(), k * self.dt)
        return k
