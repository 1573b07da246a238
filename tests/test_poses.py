"""Vehicle poses in the MCAP log: the NED / Euler -> z-up conversion, foxglove.FrameTransform messages
on /simpilot/poses, and what `rerun mcap convert` makes of them."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
from scipy.spatial.transform import Rotation

from simpilot import runner
from simpilot.blocks import Pose
from simpilot.errors import ConfigError
from simpilot.pilots.null import NullPilot
from simpilot.signals import Signal
from simpilot.sinks.mcap_log import McapLog, read_log, recover
from simpilot.sinks.poses import MAX_POSE_REPLICAS, POSES_TOPIC, pose_columns, z_up
from simpilot.task import Task, load_task
from tests.conftest import TASK, make_loop

T = np.diag([1.0, -1.0, -1.0])
S45 = np.sqrt(0.5)


def body_axes(pose):
    """The world vectors of the body's x (forward), y (left), z (up) axes: columns of a 3x3."""
    return Rotation.from_quat(z_up(np.array(pose, dtype=float))[1]).as_matrix()


def test_position_is_north_west_up():
    translation, _ = z_up(np.array([100.0, 20.0, -500.0, 0, 0, 0]))
    np.testing.assert_array_equal(translation, [100.0, -20.0, 500.0])


def test_level_north_is_the_identity():
    np.testing.assert_allclose(z_up(np.zeros(6))[1], [0, 0, 0, 1], atol=1e-15)


def test_yaw_90_points_the_nose_east_which_is_minus_y():
    _, q = z_up(np.array([0, 0, 0, 0, 0, 90.0]))
    np.testing.assert_allclose(q, [0, 0, -S45, S45], atol=1e-15)
    np.testing.assert_allclose(body_axes([0, 0, 0, 0, 0, 90.0])[:, 0], [0, -1, 0], atol=1e-15)


def test_roll_90_right_wing_down_puts_the_left_wing_up():
    _, q = z_up(np.array([0, 0, 0, 90.0, 0, 0]))
    np.testing.assert_allclose(q, [S45, 0, 0, S45], atol=1e-15)
    np.testing.assert_allclose(body_axes([0, 0, 0, 90.0, 0, 0]), [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=1e-15)


def test_pitch_30_raises_the_nose():
    np.testing.assert_allclose(body_axes([0, 0, 0, 0, 30.0, 0])[:, 0], [np.sqrt(3) / 2, 0, 0.5], atol=1e-15)


def test_any_attitude_is_t_r_t_of_the_3_2_1_rotation():
    rng = np.random.default_rng(0)
    pose = np.concatenate([rng.normal(0, 1000, (5, 3, 3)), rng.uniform(-180, 180, (5, 3, 3))], axis=-1)
    pose[..., 4] /= 2  # pitch within +-90 deg
    translation, q = z_up(pose)
    assert translation.shape == (5, 3, 3) and q.shape == (5, 3, 4)
    ned = Rotation.from_euler("ZYX", pose[..., [5, 4, 3]].reshape(-1, 3), degrees=True).as_matrix()
    np.testing.assert_allclose(Rotation.from_quat(q.reshape(-1, 4)).as_matrix(), T @ ned @ T, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0, rtol=1e-14)
    np.testing.assert_allclose(translation, pose[..., :3] * [1, -1, -1])


def test_a_pose_of_missing_signals_is_one_clear_error():
    names = ("north_ft", "east_ft", "down_ft", "roll_deg", "pitch_deg", "yaw_deg")
    assert pose_columns((Pose("pursuer", names),), names[::-1]).tolist() == [[5, 4, 3, 2, 1, 0]]
    target = Pose("target", ("tn_ft", "te_ft", "down_ft", "roll_deg", "tp_deg", "yaw_deg"))
    with pytest.raises(ConfigError, match=r"^poses name signals the run does not have \('target': tn_ft, te_ft, "
                                          r"tp_deg\)$"):
        pose_columns((Pose("pursuer", names), target), names)


PURSUER = ("north_ft", "east_ft", "down_ft", "roll_deg", "pitch_deg", "yaw_deg")
TARGET = tuple(f"target_{n}" for n in PURSUER)


def test_a_log_of_poses_the_run_lacks_stops_before_the_first_tick(task, tmp_path):
    log = McapLog(tmp_path / "bad.mcap", poses=(Pose("pursuer", PURSUER),))
    with pytest.raises(ConfigError, match=r"^poses name signals the run does not have \('pursuer': north_ft, "):
        make_loop(task, "none").run(n_replicas=1, seed=0, duration_s=1.0, sinks=(log,))
    log.close()
    assert list(tmp_path.iterdir()) == []


def path(t_s, replica):
    """(..., 12): the pursuer's then the target's pose at times t_s of replicas `replica` (broadcast)."""
    t, r = np.broadcast_arrays(np.asarray(t_s, float), np.asarray(replica, float))
    return np.stack([100 * t + 10 * r, 5 * t - r, -1000 - r, 10 * t, 2 * t, 30 * t + r,
                     3000 + 150 * t, 20 * r, -1200 + 0 * t, -5 * t, 0 * t, 180 - 5 * t], axis=-1)


class PosedVehicle:
    """The task's vehicle with two bodies flown along `path`: twelve more outputs, listed as `poses`."""

    poses = (Pose("pursuer", PURSUER), Pose("target", TARGET))

    def __init__(self, base):
        self._base, self.name = base, base.name
        self.input_signals, self.exogenous_signals = base.input_signals, base.exogenous_signals
        self.output_signals = base.output_signals + tuple(Signal(n, n.rsplit("_", 1)[1]) for n in PURSUER + TARGET)

    def observe(self, names):
        own = [s.name for s in self._base.output_signals]
        base = [n for n in names if n in own]
        self._base.observe(base)
        self._cols = [base.index(n) if n in own else len(base) + (PURSUER + TARGET).index(n) for n in names]

    def reset(self, rng, n_replicas):
        self._base.reset(rng, n_replicas)
        self._k, self._replicas = 0, np.arange(n_replicas)

    def outputs(self, u, w):
        poses = path(self._k * self._base.dt, self._replicas)
        return np.hstack([self._base.outputs(u, w), poses])[:, self._cols]

    def advance(self, u, w):
        self._base.advance(u, w)
        self._k += 1

    def design_model(self):
        return self._base.design_model()

    def parameters(self):
        return self._base.parameters()

    def close(self):
        self._base.close()


EVERY, REPLICAS, DURATION_S = 10, slice(1, None), 21.0  # replicas 1..6 of 7 logged: the poses of 1..4


@pytest.fixture(scope="module")
def posed_log(tmp_path_factory):
    """A run of the F-14 task whose vehicle has poses, through `runner.run`: (log path, task)."""
    with pytest.MonkeyPatch.context() as mp:
        make = Task.make_vehicle
        mp.setattr(Task, "make_vehicle", lambda self: PosedVehicle(make(self)))
        task = load_task(TASK)
        request = runner.LogRequest(tmp_path_factory.mktemp("poses") / "posed.mcap", every=EVERY, replicas=REPLICAS)
        out = runner.run(task, NullPilot(task.controls, task.dt_s), n_replicas=7, seed=0, duration_s=DURATION_S,
                         log_path=request)
    return out.log_path, task


def expected_poses(task):
    """(ticks, replicas, poses, 6) of the logged ticks and pose replicas, and those ticks' times in ns."""
    ticks = np.arange(0, int(round(DURATION_S / task.dt_s)), EVERY)
    replicas = np.arange(1, 1 + MAX_POSE_REPLICAS)
    poses = path(ticks[:, None] * task.dt_s, replicas[None, :]).reshape(len(ticks), len(replicas), 2, 6)
    return poses, [int(round(k * task.dt_s * 1e9)) for k in ticks.tolist()]


FRAMES = [f"replica_{r}/{p}" for r in range(1, 1 + MAX_POSE_REPLICAS) for p in ("pursuer", "target")]


def test_the_log_has_one_frame_transform_per_tick_pose_and_replica(posed_log):
    path_, task = posed_log
    poses, times_ns = expected_poses(task)
    with open(path_, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        channels = [c for c in summary.channels.values() if c.topic == POSES_TOPIC]
        assert len(channels) == 1 and channels[0].message_encoding == "protobuf"
        assert summary.schemas[channels[0].schema_id].name == "foxglove.FrameTransform"
        assert channels[0].metadata["child_frames"].split() == FRAMES
        msgs = [(m.log_time, m.publish_time, d) for _, _, m, d in reader.iter_decoded_messages(topics=[POSES_TOPIC])]
        signal_times = [m.log_time for _, _, m in reader.iter_messages(topics=["/simpilot/signals"])]
    assert len(msgs) == len(times_ns) * len(FRAMES)
    assert signal_times == times_ns
    assert [t for t, _, _ in msgs] == [t for _, t, _ in msgs] == [t for t in times_ns for _ in FRAMES]
    assert [d.timestamp.ToNanoseconds() for _, _, d in msgs] == [t for t in times_ns for _ in FRAMES]
    assert {d.parent_frame_id for _, _, d in msgs} == {"world"}
    assert [d.child_frame_id for _, _, d in msgs] == FRAMES * len(times_ns)
    translation, rotation = z_up(poses.reshape(-1, 6))
    got_t = np.array([[d.translation.x, d.translation.y, d.translation.z] for _, _, d in msgs])
    got_q = np.array([[d.rotation.x, d.rotation.y, d.rotation.z, d.rotation.w] for _, _, d in msgs])
    np.testing.assert_allclose(got_t, translation, rtol=1e-15)
    np.testing.assert_allclose(got_q, rotation, rtol=1e-15, atol=1e-15)
    # the pose signals themselves are logged too, for every logged replica
    log = read_log(path_)
    np.testing.assert_array_equal(log.replicas, np.arange(1, 7))
    np.testing.assert_allclose(log["target_yaw_deg"][0], 180 - 5 * log.time_s)


def test_a_cut_log_with_poses_recovers(posed_log, tmp_path):
    path_, task = posed_log
    cut = tmp_path / "cut.mcap.partial"
    cut.write_bytes(path_.read_bytes()[: path_.stat().st_size // 2])
    recovered, log = recover(cut)
    assert log.metadata["status"] == "recovered" and 0 < log.time_s.size < 210
    with open(recovered, "rb") as fh:
        n_poses = sum(1 for _ in make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
            topics=[POSES_TOPIC]))
    assert 0 < n_poses < 210 * len(FRAMES)  # its complete chunks' (a chunk ends where it fills)


def rerun_transforms(rrd: Path) -> dict[str, np.ndarray]:
    """The Transform3D rows rerun made of /simpilot/poses, as columns."""
    from rerun.chunk import RrdReader  # the Python API of the rerun CLI's own version

    chunks = RrdReader(rrd).stream().filter(content=POSES_TOPIC, is_static=False).to_chunks()
    assert {c.entity_path for c in chunks} == {POSES_TOPIC}
    table = pa.Table.from_batches([c.to_record_batch() for c in chunks])
    table = table.sort_by("rerun.controls.RowId")  # the order rerun read the messages in

    def first(name):  # one value per row (Transform3D components are lists)
        return table[name].combine_chunks().flatten()

    return {"log_time_ns": table["message_log_time"].cast(pa.int64()).to_numpy(),
            "timestamp_ns": table["timestamp"].cast(pa.int64()).to_numpy(),
            "child": np.array(first("Transform3D:child_frame").to_pylist()),
            "parent": np.array(first("Transform3D:parent_frame").to_pylist()),
            "translation": np.array(first("Transform3D:translation").to_pylist()),
            "quaternion": np.array(first("Transform3D:quaternion").to_pylist())}


def test_rerun_turns_the_poses_into_transforms(posed_log, tmp_path):
    path_, task = posed_log
    rrd = tmp_path / "posed.rrd"
    rerun = Path(sys.executable).with_name("rerun")
    proc = subprocess.run([str(rerun), "mcap", "convert", str(path_), "-o", str(rrd)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    got = rerun_transforms(rrd)
    poses, times_ns = expected_poses(task)
    n = len(times_ns) * len(FRAMES)
    assert all(len(v) == n for v in got.values())
    order = np.lexsort((got["child"], got["log_time_ns"]))  # by time, then frame (their names sort as FRAMES)
    np.testing.assert_array_equal(got["log_time_ns"][order], np.repeat(times_ns, len(FRAMES)))
    np.testing.assert_array_equal(got["timestamp_ns"][order], np.repeat(times_ns, len(FRAMES)))
    assert got["child"][order].tolist() == FRAMES * len(times_ns) and set(got["parent"]) == {"world"}
    translation, rotation = z_up(poses.reshape(-1, 6))
    np.testing.assert_allclose(got["translation"][order], translation, rtol=1e-6, atol=1e-3)  # float32
    np.testing.assert_allclose(got["quaternion"][order], rotation, atol=1e-6)
