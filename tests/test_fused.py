"""The fused run (`simpilot.fused`): a run of linear blocks stepped as one discrete system gives the generic loop's
signals and scores to rounding from the same random draws, is checked for divergence and reports progress as the
generic loop does, stops at a whole simulated second, and anything not linear takes the generic loop."""

import cProfile
import pstats

import numpy as np
import pytest

import simpilot.loop
from simpilot import noise
from simpilot.errors import SimulationError
from simpilot.fused import GENERIC_CALLS_AT_LEAST, FusedSystem, calls_per_tick
from simpilot.noise import NoiseSource
from simpilot.sinks.scores import ScoreAccumulator
from simpilot.task import load_task
from tests.conftest import ROOT, SMALL, designed, fixed_elevation, make_loop, shifted_lab_task

GUST = ROOT / "tests" / "data" / "gust_task.toml"  # a vehicle with an exogenous input from the disturbance
HOVER = ROOT / "tasks" / "ah1_hover.toml"  # sines and filtered noise together, a 29-state vehicle
#: fused and generic signals agree to this fraction of the largest value
ROUNDING = 1e-9


class Recorder:
    """Every tick of `signals`, taken a block of ticks at a time (`blocks.Sink.record_block`), or tick by tick."""

    def __init__(self, signals, blocks=True, stop_at=None, loop=None):
        self.signals, self.stop_at, self.loop = tuple(signals), stop_at, loop
        if blocks:
            self.record_block = self._record_block
        self.ticks, self.frames = [], []

    def start(self, stream):
        self.ticks, self.frames = [], []

    def record(self, k, values):
        self._record_block(k, values[None])

    def _record_block(self, k0, values):
        self.ticks.extend(range(k0, k0 + len(values)))
        self.frames.extend(np.array(values))
        if self.stop_at is not None and self.ticks[-1] >= self.stop_at:
            self.loop.request_stop()

    def close(self):
        pass


def linear_signals(task):
    return [n for n in task.signals.names if task.signals.is_linear(n)]


def flown(task, pilot, n, monkeypatch=None, duration=3.0, seed=11, **kw):
    """(loop, result, signals (n_ticks, n, n_signals), scores) of a run recording every linear signal; the generic
    loop when `monkeypatch` is given (nothing is fused)."""
    if monkeypatch is not None:
        monkeypatch.setattr(simpilot.loop, "fuse", lambda *args: None)
    loop = make_loop(task, pilot)
    recorder, scores = Recorder(linear_signals(task)), ScoreAccumulator(task.scores, task.signals, 50)
    result = loop.run(n_replicas=n, seed=seed, duration_s=duration, sinks=(recorder, scores), **kw)
    if monkeypatch is not None:
        monkeypatch.undo()
    assert recorder.ticks == list(range(result.n_ticks))
    return loop, result, np.array(recorder.frames), scores.results()


def assert_same_run(task, pilot, n, monkeypatch, duration=3.0):
    loop, result, signals, scores = flown(task, pilot, n, duration=duration)
    generic, expected, reference, reference_scores = flown(task, pilot, n, monkeypatch, duration=duration)
    assert loop.fused is not None and generic.fused is None
    assert result == expected and signals.shape == reference.shape == (result.n_ticks, n, len(linear_signals(task)))
    assert np.max(np.abs(signals - reference)) <= ROUNDING * np.max(np.abs(reference))
    assert scores.keys() == reference_scores.keys() == set(task.scores)
    for name in task.scores:
        np.testing.assert_allclose(scores[name], reference_scores[name], rtol=ROUNDING, atol=0)


@pytest.mark.parametrize("pilot", ["crossover", "ocm"])
@pytest.mark.parametrize("n", [1, 3])
def test_a_fused_run_is_the_generic_loop_to_rounding(task, pilot, n, monkeypatch):
    """The F-14 under the sum of sines: every signal a sink can read (the root sum of squares aside) and every score,
    with the OCM's noises drawn from the same generator."""
    assert_same_run(task, pilot, n, monkeypatch)


@pytest.mark.parametrize("path,pilot", [(GUST, "crossover"), (SMALL, "ocm"), (SMALL, "crossover"), (SMALL, "none"),
                                        (HOVER, "ocm")],
                         ids=["gust-crossover", "lab-ocm", "lab-crossover", "lab-none", "hover-ocm"])
def test_other_linear_tasks_fuse_to_rounding(path, pilot, monkeypatch):
    """An exogenous input, filtered noise, the hands-off pilot, sines and noise in one filter with the OCM's cue
    delays of the hover."""
    assert_same_run(load_task(path), pilot, 2, monkeypatch, duration=2.0)


def test_a_hover_batch_over_m_s_tiles_is_the_generic_loop_to_rounding(monkeypatch):
    """The hover's OCM at 50 replicas: M multiplied over its tiles (a run added to its rows among them), every tile's
    rows and columns within M and each entry of M in one tile, and the run the generic loop's to 1e-12."""
    hover, n = load_task(HOVER), 50
    monkeypatch.setattr(FusedSystem, "pays", lambda self, n_replicas, generic_calls: True)  # not the point here
    loop, result, signals, scores = flown(hover, "ocm", n, duration=1.0)
    monkeypatch.undo()
    M, tiles = loop.fused.step_matrix, loop.fused.tiles(n)
    assert len(tiles) > 2 and any(added for _, _, added in tiles)
    covered = np.zeros(M.shape, dtype=int)
    for rows, cols, _ in tiles:
        covered[rows, cols] += 1
    assert covered.max() == 1 and np.all(covered[M != 0] == 1) and covered.sum() < M.size
    _, expected, reference, reference_scores = flown(hover, "ocm", n, monkeypatch, duration=1.0)
    assert result == expected
    assert np.max(np.abs(signals - reference)) <= 1e-12 * np.max(np.abs(reference))
    for name in hover.scores:
        np.testing.assert_allclose(scores[name], reference_scores[name], rtol=1e-12, atol=0)


@pytest.mark.parametrize("pilot", ["crossover", "ocm"])
def test_an_operating_point_and_display_offsets_fuse_to_rounding(tmp_path, pilot, monkeypatch):
    """The lab task's x_deg about 5 deg (`test_plant`): the signals' constant and the pilot's display offsets."""
    path = shifted_lab_task(tmp_path)
    shifted = load_task(path)
    assert np.any(designed(shifted, pilot).display_offsets)
    assert_same_run(shifted, designed(shifted, pilot), 2, monkeypatch)


def test_a_pilot_flying_some_of_the_inputs_fuses_to_rounding(task, monkeypatch):
    from simpilot.pilots.crossover.block import CrossoverPilot

    pitch = CrossoverPilot([designed(task, "crossover").axes[0]], ("delta_ep_in",), task.dt_s)
    assert_same_run(task, pitch, 2, monkeypatch)


def test_what_is_not_linear_takes_the_generic_loop(task):
    """The structural pilot's switch, a root sum of squares read, real time; and a batch too large to pay."""
    structural = make_loop(task, "structural")
    structural.run(n_replicas=1, seed=0, duration_s=0.1, sinks=(ScoreAccumulator(task.scores, task.signals, 0),))
    assert structural.fused is None
    loop = make_loop(task, "crossover")
    loop.run(n_replicas=1, seed=0, duration_s=0.1, sinks=(Recorder(["los_deg"]),))  # a root sum of squares
    assert loop.fused is None
    loop.run(n_replicas=1, seed=0, duration_s=0.05, realtime=True)
    assert loop.fused is None
    scores = ScoreAccumulator(task.scores, task.signals, 0)
    loop.run(n_replicas=1000, seed=0, duration_s=0.05, sinks=(scores,))
    assert loop.fused is not None
    loop.run(n_replicas=2000, seed=0, duration_s=0.05, sinks=(scores,))
    assert loop.fused is None


def test_the_generic_ticks_calls_are_counted_and_decide_where_fusing_pays(task):
    """`calls_per_tick` counts one more tick's Python calls, whatever the host's speed, under a profiler of the
    caller's too (cProfile's, which sys.setprofile could not restore), and raises what the run raises; a generic loop
    of more calls per tick is worth fusing to larger batches."""
    def work():
        return None

    def ticks(n_ticks):
        for _ in range(3 * n_ticks):
            work()

    profiler = cProfile.Profile()
    with profiler:
        assert calls_per_tick(ticks) == 3
        work()  # the caller's profiler still sees its thread
    assert any(name == "work" for (_, _, name) in pstats.Stats(profiler).stats)

    def failing(n_ticks):
        raise SimulationError("diverged")

    with pytest.raises(SimulationError, match="diverged"):
        calls_per_tick(failing)
    loop, scores = make_loop(task, "crossover"), ScoreAccumulator(task.scores, task.signals, 0)
    loop.run(n_replicas=1, seed=0, duration_s=0.05, sinks=(scores,))
    assert loop.fused is not None and not loop._generic_calls  # fused against the least a generic tick calls
    loop.run(n_replicas=1000, seed=0, duration_s=0.02, sinks=(scores,))
    (calls,) = loop._generic_calls.values()
    assert GENERIC_CALLS_AT_LEAST < calls < 60  # the F-14 crossover's loop: 22
    assert loop.fused.pays(1000, calls) and not loop.fused.pays(2000, calls) and loop.fused.pays(2000, 2 * calls)


def test_the_hover_comparisons_batches_are_fused():
    """Seed 001's condition 12 (platform motion, the longer delay) in its Monte Carlo chunks of 50: its generic tick
    makes about twice the F-14 crossover's calls, and it is fused (measured 1.4x faster there), but not at 300
    (measured 0.95x)."""
    hover = load_task(HOVER, "filtered_noise", "c12_moving_platform_delay")
    loop = make_loop(hover, "ocm")
    for n, fused in ((50, True), (300, False)):
        loop.run(n_replicas=n, seed=0, duration_s=0.02, sinks=(ScoreAccumulator(hover.scores, hover.signals, 0),))
        assert (loop.fused is not None) == fused
    (calls,) = loop._generic_calls.values()
    assert 35 < calls < 70  # 46


def resets_seen(patch) -> list[int]:
    """The replicas of every reset of a fused system from now on (`patch`: a pytest MonkeyPatch)."""
    resets, reset = [], FusedSystem.reset

    def spied(self, n_replicas, span_ticks):
        resets.append(n_replicas)
        reset(self, n_replicas, span_ticks)

    patch.setattr(FusedSystem, "reset", spied)
    return resets


def batches_flown(loop, task, sizes, seeds, together, duration):
    """Each batch's (signals, scores) of `sizes` replicas seeded by `seeds`, by `Loop.run_together` or by one `run`
    per batch, and the replicas every reset of the fused system was for."""
    sinks = [(Recorder(linear_signals(task)), ScoreAccumulator(task.scores, task.signals, 50)) for _ in sizes]
    batches = [(n, seed, batch_sinks) for n, seed, batch_sinks in zip(sizes, seeds, sinks)]
    with pytest.MonkeyPatch.context() as patch:
        resets = resets_seen(patch)
        if together:
            results = loop.run_together(batches, duration_s=duration)
        else:
            results = [loop.run(n_replicas=n, seed=seed, duration_s=duration, sinks=s) for n, seed, s in batches]
    assert [r.n_replicas for r in results] == list(sizes)
    assert {r.n_ticks for r in results} == {round(duration / task.dt_s)}
    return [(np.array(recorder.frames), scores.results()) for recorder, scores in sinks], resets


@pytest.mark.parametrize("path", [SMALL, HOVER], ids=["lab-filtered-noise", "hover-sines-and-noise"])
def test_batches_flown_side_by_side_are_their_own_runs_to_rounding(path, monkeypatch):
    """`Loop.run_together`: batches of their own sizes and seeds flown as one fused batch (one reset for all their
    replicas), the disturbance's and the OCM's noises drawn by copies of the blocks from each batch's seed, give each
    batch's sinks its own run's signals and scores to 1e-12; a loop that does not fuse flies them one after another,
    with its runs' numbers exactly."""
    task, sizes, seeds = load_task(path), (3, 1, 2), np.random.SeedSequence(4).spawn(3)
    loop = make_loop(task, "ocm")
    together, resets = batches_flown(loop, task, sizes, seeds, True, 1.0)
    alone, alone_resets = batches_flown(loop, task, sizes, seeds, False, 1.0)
    assert resets == [sum(sizes)] and alone_resets == list(sizes)
    for (signals, scores), (reference, reference_scores) in zip(together, alone):
        assert signals.shape == reference.shape and np.any(reference)
        assert np.max(np.abs(signals - reference)) <= 1e-12 * np.max(np.abs(reference))
        assert scores.keys() == set(task.scores)
        for name in task.scores:
            np.testing.assert_allclose(scores[name], reference_scores[name], rtol=1e-12, atol=0)
    assert not np.allclose(together[0][0][:, 0], together[2][0][:, 0])  # every batch has its own draws
    monkeypatch.setattr(simpilot.loop, "fuse", lambda *args: None)
    generic = make_loop(task, "ocm")
    one_by_one, no_resets = batches_flown(generic, task, sizes, seeds, True, 1.0)
    expected, _ = batches_flown(generic, task, sizes, seeds, False, 1.0)
    assert not no_resets
    for (signals, scores), (reference, reference_scores) in zip(one_by_one, expected):
        np.testing.assert_array_equal(signals, reference)
        for name in task.scores:
            np.testing.assert_array_equal(scores[name], reference_scores[name])


def test_batches_that_do_not_pay_or_read_other_signals_fly_one_after_another(task):
    """The largest batch decides whether fusing pays (the F-14 crossover: to 1,684 replicas); sinks of the batches
    reading other signals take one run each."""
    loop = make_loop(task, "crossover")

    def scores():
        return (ScoreAccumulator(task.scores, task.signals, 0),)

    with pytest.MonkeyPatch.context() as patch:
        resets = resets_seen(patch)
        loop.run_together([(1000, 0, scores()), (1000, 1, scores())], duration_s=0.02)
        assert resets == [2000]
        results = loop.run_together([(2000, 0, scores()), (10, 1, scores())], duration_s=0.02)
        assert resets == [2000, 10] and [r.n_replicas for r in results] == [2000, 10]  # the 2,000 generic, the 10 fused
        loop.run_together([(2, 0, (Recorder(["mu_error_deg"]),)), (2, 1, (Recorder(["lambda_deg"]),))],
                          duration_s=0.02)
        assert resets == [2000, 10, 2, 2]


def test_a_stop_ends_batches_flown_together_or_one_after_another(task):
    """Asked for during tick 123 of the first batch: side by side, every batch ends at 2 s; one after another (their
    sinks read other signals), the first ends there and the next before its first tick."""
    loop = make_loop(task, "crossover")
    for other, ticks in (("mu_error_deg", [200, 200]), ("lambda_deg", [200, 0])):
        stopper, second = Recorder(["mu_error_deg"], stop_at=123, loop=loop), Recorder([other])
        results = loop.run_together([(2, 0, (stopper,)), (3, 1, (second,))], duration_s=10.0)
        assert [r.n_ticks for r in results] == ticks and {r.status for r in results} == {"interrupted"}
        assert len(stopper.ticks) == 200 and len(second.ticks) == ticks[1]


def test_one_draw_of_many_ticks_is_the_draws_tick_by_tick():
    """numpy fills standard_normal in C order from one stream: (T, n, w) at once equals T draws of (n, w), so that a
    fused run can take a span of the OCM's noises at once (`NoiseSource.take`)."""
    whole = np.random.default_rng(5).standard_normal((37, 3, 6))
    rng = np.random.default_rng(5)
    np.testing.assert_array_equal(whole, np.array([rng.standard_normal((3, 6)) for _ in range(37)]))


@pytest.mark.parametrize("threaded", [True, False])
def test_noise_taken_in_spans_is_the_noise_of_each_tick(threaded, monkeypatch):
    monkeypatch.setattr(noise, "THREADED", threaded)
    ticks, spans = NoiseSource(4), NoiseSource(4)
    ticks.reset(np.random.default_rng(2), 3)
    spans.reset(np.random.default_rng(2), 3)
    one_by_one = np.array([ticks.next() for _ in range(300)])
    taken = np.concatenate([spans.take(n) for n in (1, 63, 100, 7, 129)])
    np.testing.assert_array_equal(taken, one_by_one)
    ticks.close()
    spans.close()


def test_a_stop_ends_a_fused_run_at_a_whole_second(task):
    """Asked for during tick 123 (by a sink taking blocks, as Ctrl-C would during a span), the run ends at 2 s: every
    sink has seen the same whole ticks; a sink taking ticks one by one ends it after the tick, as the generic loop."""
    loop = make_loop(task, "crossover")
    stopper = Recorder(["mu_error_deg"], stop_at=123, loop=loop)
    scores = ScoreAccumulator(task.scores, task.signals, 0)
    result = loop.run(n_replicas=2, seed=0, duration_s=10.0, sinks=(stopper, scores))
    assert loop.fused is not None and result.status == "interrupted" and result.n_ticks == 200
    assert stopper.ticks == list(range(200)) and scores.n_ticks == 200
    ticking = Recorder(["mu_error_deg"], blocks=False, stop_at=123, loop=loop)
    result = loop.run(n_replicas=2, seed=0, duration_s=10.0, sinks=(ticking, scores))
    assert loop.fused is not None and result.n_ticks == 124 and ticking.ticks == list(range(124))
    loop.request_stop()  # before the run: it ends before its first tick
    assert loop.run(n_replicas=2, seed=0, duration_s=10.0, sinks=(scores,)).n_ticks == 0


def test_progress_is_told_every_simulated_second(task, monkeypatch):
    told = {}
    for mode in ("fused", "generic"):
        if mode == "generic":
            monkeypatch.setattr(simpilot.loop, "fuse", lambda *args: None)
        calls = told[mode] = []
        loop = make_loop(task, "ocm")
        loop.run(n_replicas=2, seed=0, duration_s=3.5, sinks=(ScoreAccumulator(task.scores, task.signals, 0),),
                 progress=lambda k, late: calls.append((k, late)))
        assert (loop.fused is None) == (mode == "generic")
    assert told["fused"] == told["generic"] == [(0, None), (100, None), (200, None), (300, None)]


def test_divergence_is_reported_as_the_generic_loop_reports_it(tmp_path, monkeypatch):
    bad = load_task(fixed_elevation(tmp_path, -3.0), variant="unit_intensity")
    messages = []
    for generic in (False, True):
        with pytest.raises(SimulationError) as raised:
            flown(bad, designed(bad, "crossover"), 3, monkeypatch if generic else None, duration=60.0, seed=0)
        messages.append(str(raised.value))
    assert messages[0] == messages[1] == ("vehicle state 'w' of replica 2 diverged at t = 3.00 s (value -3.46e+06): "
                                          "the closed loop is unstable")
