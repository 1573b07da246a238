"""The run around a vehicle that is not linear (`fused.AroundSystem`): the JSBSim A-4 flown with the pilot, its
displays and the sink signals as one system gives the generic loop's signals and scores to rounding from the same
draws, stops and reports progress as the generic loop does, and a batch too large to pay flies block by block."""

import numpy as np
import pytest

import simpilot.loop
from simpilot.fused import AroundSystem
from simpilot.sinks.scores import ScoreAccumulator
from simpilot.task import load_task
from tests.conftest import ROOT, designed
from tests.test_fused import Recorder, linear_signals

TASK = ROOT / "tasks" / "a4_windup_turn.toml"


@pytest.fixture(scope="module")
def a4():
    return load_task(TASK)


def flown(task, pilot, n, generic=False, duration=2.0, **kw):
    """(loop, result, recorded signals (n_ticks, n, n_signals), scores, progress calls) of a run recording every
    linear signal; block by block when `generic`."""
    loop = simpilot.loop.Loop(task.make_vehicle(), task.make_disturbance(), designed(task, pilot), task.signals,
                              task.dt_s)
    if generic:
        loop._around_for = lambda *args: None
    recorder, scores, told = Recorder(linear_signals(task)), ScoreAccumulator(task.scores, task.signals, 50), []
    result = loop.run(n_replicas=n, seed=5, duration_s=duration, sinks=(recorder, scores),
                      progress=lambda k, late: told.append((k, late)), **kw)
    assert (loop.around is None) == generic
    return loop, result, np.array(recorder.frames), scores.results(), told


@pytest.mark.parametrize("pilot,n", [("ocm", 1), ("ocm", 2), ("crossover", 1)])
def test_a_run_around_the_vehicle_is_the_generic_loop_to_rounding(a4, pilot, n, monkeypatch):
    """Around at 2 replicas too, where it does not pay."""
    monkeypatch.setattr(AroundSystem, "pays", lambda self, n_replicas, replaced_calls: True)
    loop, result, signals, scores, told = flown(a4, pilot, n)
    _, expected, reference, reference_scores, reference_told = flown(a4, pilot, n, generic=True)
    assert loop.fused is None and result == expected and told == reference_told == [(0, None), (100, None)]
    assert signals.shape == reference.shape == (200, n, len(linear_signals(a4))) and np.any(reference)
    assert np.max(np.abs(signals - reference)) <= 1e-9 * np.max(np.abs(reference))
    assert scores.keys() == reference_scores.keys() == set(a4.scores)
    for name in a4.scores:
        np.testing.assert_allclose(scores[name], reference_scores[name], rtol=1e-9, atol=0)


def test_the_step_gathers_the_states_the_map_copies_and_multiplies_the_rest(a4):
    """The A-4 OCM's map: 186 of its 210 states are copies (one entry 1 per row of F: its delay lines), gathered;
    the other 26 rows are one product; together F times the record."""
    loop = simpilot.loop.Loop(a4.make_vehicle(), a4.make_disturbance(), designed(a4, "ocm"), a4.signals, a4.dt_s)
    loop.run(n_replicas=1, seed=0, duration_s=0.02, sinks=(ScoreAccumulator(a4.scores, a4.signals, 0),))
    around = loop.around
    F, c = around.step_matrix, around.n_copied
    assert (c, around.dense_step.shape) == (186, (26, 225)) and F.shape == (212, 225)
    assert np.all(F[np.arange(c), around.sources] == 1.0) and np.count_nonzero(F[:c]) == c
    record = np.random.default_rng(1).normal(size=(225, 3))
    after = np.zeros_like(record)
    around.step(record, after)
    np.testing.assert_allclose(after[:212], F @ record, rtol=1e-13, atol=1e-13)
    assert not after[212:].any()


def test_a_stop_ends_a_run_around_the_vehicle_after_its_tick(a4):
    loop = simpilot.loop.Loop(a4.make_vehicle(), a4.make_disturbance(), designed(a4, "ocm"), a4.signals, a4.dt_s)
    stopper = Recorder(["mu_error_deg"], blocks=False, stop_at=123, loop=loop)
    result = loop.run(n_replicas=1, seed=0, duration_s=10.0, sinks=(stopper,))
    assert loop.around is not None and result.status == "interrupted" and result.n_ticks == 124
    assert stopper.ticks == list(range(124))


def test_sinks_taking_blocks_get_the_ticks_before_a_stop_within_a_second(a4):
    """Block sinks get a second's signals at a time around the vehicle; a stop asked for at tick 100 (by the
    progress call) ends the run after it, and they have ticks 0-100, the generic loop's."""
    def stopped(generic):
        loop = simpilot.loop.Loop(a4.make_vehicle(), a4.make_disturbance(), designed(a4, "ocm"), a4.signals, a4.dt_s)
        if generic:
            loop._around_for = lambda *args: None
        recorder = Recorder(linear_signals(a4))
        result = loop.run(n_replicas=1, seed=3, duration_s=3.0, sinks=(recorder,),
                          progress=lambda k, late: k == 100 and loop.request_stop())
        assert (loop.around is None) == generic and result.status == "interrupted" and result.n_ticks == 101
        return recorder
    got, want = stopped(False), stopped(True)
    assert got.ticks == want.ticks == list(range(101))
    np.testing.assert_allclose(np.array(got.frames), np.array(want.frames), rtol=1e-9, atol=1e-12)


def test_a_large_batch_flies_block_by_block(a4):
    """The OCM's map around the A-4 (186 states copied, a 26 x 225 product) against the blocks' part of a generic
    tick (its calls counted once per loop): it pays at 1 replica, not at 2 (measured 0.98x) or 50."""
    loop = simpilot.loop.Loop(a4.make_vehicle(), a4.make_disturbance(), designed(a4, "ocm"), a4.signals, a4.dt_s)
    for n, around in ((50, False), (2, False), (1, True)):
        loop.run(n_replicas=n, seed=0, duration_s=0.02, sinks=(ScoreAccumulator(a4.scores, a4.signals, 0),))
        assert (loop.around is not None) == around
        assert bool(loop._replaced_calls) == around  # counted only where it can pay
    (calls,) = loop._replaced_calls.values()
    assert 10 < calls < 60  # 21


@pytest.mark.parametrize("case", ["gust", "operating-point"])
def test_exogenous_inputs_and_display_offsets_around_a_vehicle_to_rounding(case, tmp_path, monkeypatch):
    """Linear tasks flown around their vehicle as if it were not linear (nothing fused): a vehicle input from the
    disturbance (`tests/data/gust_task.toml`), and the lab task about an operating point with the pilot's display
    offsets (`test_plant`)."""
    from tests.conftest import shifted_lab_task
    from tests.test_fused import GUST

    task = load_task(GUST if case == "gust" else shifted_lab_task(tmp_path))
    pilot = "crossover" if case == "gust" else "ocm"
    assert case == "gust" or np.any(designed(task, pilot).display_offsets)
    monkeypatch.setattr(simpilot.loop, "fuse", lambda *args: None)
    monkeypatch.setattr(AroundSystem, "pays", lambda self, n_replicas, replaced_calls: True)
    _, result, signals, scores, _ = flown(task, pilot, 2)
    _, expected, reference, reference_scores, _ = flown(task, pilot, 2, generic=True)
    assert result == expected and np.any(reference)
    assert np.max(np.abs(signals - reference)) <= 1e-9 * np.max(np.abs(reference))
    for name in task.scores:
        np.testing.assert_allclose(scores[name], reference_scores[name], rtol=1e-9, atol=0)


def test_a_pilot_without_displays_flies_around_the_vehicle(a4):
    """The hands-off pilot has a discrete map but no displays: around the vehicle its tick makes 5 calls in place
    of the blocks' 7 to 9 (measured 1.06x at 1 replica), and its run is the generic loop's."""
    loop, result, signals, scores, _ = flown(a4, "none", 1, duration=1.0)
    _, expected, reference, reference_scores, _ = flown(a4, "none", 1, generic=True, duration=1.0)
    assert loop.fused is None and result == expected and result.n_ticks == 100
    assert np.max(np.abs(signals - reference)) <= 1e-9 * np.max(np.abs(reference))
    for name in a4.scores:
        np.testing.assert_allclose(scores[name], reference_scores[name], rtol=1e-9, atol=0)
