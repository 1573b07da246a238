"""MCAP logs: round trip, reproducibility, protobuf decoding, clean failure."""

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from simpilot import runner
from simpilot.errors import SimpilotError
from simpilot.log import McapLog, read_log
from simpilot.loop import Loop, MemoryRecorder
from simpilot.pilots import make_pilot


def test_round_trip_is_exact(task, tmp_path):
    path = tmp_path / "run.mcap"
    loop = Loop(task, make_pilot("crossover", task))
    rec = MemoryRecorder()
    log = McapLog(path, task.signal_names, task.dt_s, 3, block_ticks=37)
    res = loop.run(n_replicas=3, seed=2, duration_s=3.0, sinks=(rec, log))
    log.finish(res.status, {"seed": "2"})
    a = rec.array()
    got = read_log(path)
    assert got.metadata["status"] == "completed" and got.metadata["seed"] == "2"
    np.testing.assert_array_equal(got.time_s, np.arange(300) * task.dt_s)
    for j, name in enumerate(task.signal_names):
        np.testing.assert_array_equal(got[name], a[:, :, j].T)
    with pytest.raises(SimpilotError, match="no signal"):
        got["nonsense"]


def test_protobuf_decoder_reads_the_fast_encoding(task, tmp_path):
    out = runner.run(task, "crossover", n_replicas=2, seed=1, duration_s=21.0, log_path=tmp_path / "r.mcap")
    log = read_log(out.log_path)
    with open(out.log_path, "rb") as fh:
        msgs = list(make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
            topics=["/simpilot/signals"]))
    assert len(msgs) == 2100
    m = msgs[1234].decoded_message
    assert list(m.replica) == [0, 1] and m.time_s == pytest.approx(12.34)
    assert list(m.mu_error_deg) == list(log["mu_error_deg"][:, 1234])
    assert list(m.delta_ep_in) == list(log["delta_ep_in"][:, 1234])


def test_fast_and_protobuf_decoding_agree(task, tmp_path):
    """The reader's numpy path and its protobuf fallback (forced by a wrong layout) agree."""
    from simpilot.log import _decode

    out = runner.run(task, "none", n_replicas=3, seed=1, duration_s=20.5, log_path=tmp_path / "d.mcap")
    with open(out.log_path, "rb") as fh:
        items = list(make_reader(fh).iter_messages(topics=["/simpilot/signals"]))
    schema = items[0][0]
    data = [m.data for _, _, m in items[:40]]
    fast = _decode(schema, 3, data)
    slow = _decode(schema, 2, data)  # layout mismatch: every message is decoded by protobuf
    assert fast.keys() == slow.keys()
    for name in fast:
        np.testing.assert_array_equal(fast[name], slow[name])


def test_metadata_makes_the_run_reproducible(task, tmp_path):
    out = runner.run(task, "crossover", n_replicas=2, seed=9, duration_s=21.0, log_path=tmp_path / "a.mcap")
    meta = read_log(out.log_path).metadata
    assert meta["task_toml"] == task.path.read_text()
    assert meta["aircraft_toml"] == task.aircraft.path.read_text()
    assert meta["seed"] == "9" and float(meta["dt_s"]) == task.dt_s and meta["pilot"] == "crossover"
    assert "numpy" in meta["versions"] and "phases_rad" in meta["sines"]


def test_identical_seeds_give_identical_logs(task, tmp_path):
    paths = []
    for name, seed in (("a", 5), ("b", 5), ("c", 6)):
        paths.append(runner.run(task, "crossover", n_replicas=2, seed=seed, duration_s=21.0,
                                log_path=tmp_path / f"{name}.mcap").log_path)
    a, b, c = (p.read_bytes() for p in paths)
    assert a == b
    assert a != c


def test_failed_run_leaves_no_log(tmp_path):
    from simpilot.errors import SimulationError
    from simpilot.task import load_task
    from tests.conftest import TASK, write_variant

    bad = load_task(write_variant(tmp_path, TASK, "gain = 0.3        # in/deg", "gain = -3.0"))
    with pytest.raises(SimulationError):
        runner.run(bad, "crossover", duration_s=80.0, log_path=tmp_path / "bad.mcap")
    assert list(tmp_path.glob("bad.mcap*")) == []


def test_interrupted_run_is_finalised(task, tmp_path):
    path = tmp_path / "stop.mcap"
    loop = Loop(task, make_pilot("crossover", task))
    log = McapLog(path, task.signal_names, task.dt_s, 1)

    class StopAt:
        columns = ()

        def record(self, k, values):
            if k == 250:
                loop.request_stop()

    res = loop.run(n_replicas=1, seed=0, duration_s=30.0, sinks=(log, StopAt()))
    log.finish(res.status, {})
    got = read_log(path)
    assert got.metadata["status"] == "interrupted"
    assert got["mu_error_deg"].shape == (1, 251)


def test_not_a_log(tmp_path):
    p = tmp_path / "x.mcap"
    p.write_bytes(b"not an mcap file at all")
    with pytest.raises(SimpilotError, match="not a readable MCAP"):
        read_log(p)
