"""Poses of the bodies a vehicle moves as ``foxglove.FrameTransform`` messages: Foxglove's 3-D panel shows
them as they are, ``rerun mcap convert`` turns them into Transform3D rows (parent and child frames).

A `Pose` gives a body's position in a local north-east-down frame (ft) and the 3-2-1 Euler angles (deg)
of its forward-right-down axes: R = Rz(yaw) Ry(pitch) Rx(roll) takes body vectors to NED. Viewers draw
z up, so with T = diag(1, -1, -1) (the half turn about x, T = T^-1):

* parent frame ``world``: x north, y west, z up; translation = T p_ned, in ft as the signals (a viewer
  reads a unit as a metre);
* child frame ``replica_R/FRAME`` (R the run's replica number): body axes x forward, y left, z up, with
  rotation T R T, whose quaternion is R's with its y and z parts negated;
* timestamp: the tick's sim time, as the message's log and publish times (those of the signals topic).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform

from ..blocks import Pose
from ..errors import ConfigError

POSES_TOPIC = "/simpilot/poses"
WORLD_FRAME = "world"
#: the logged replicas whose poses are logged (the first ones): a big batch's log stays small
MAX_POSE_REPLICAS = 4
_Z_UP = np.array([1.0, -1.0, -1.0])  # T = diag(1, -1, -1), and its action on a quaternion's x, y, z


def pose_columns(poses: Sequence[Pose], names: Sequence[str]) -> np.ndarray:
    """(n_poses, 6) columns of `names` holding each pose's signals; a ConfigError names every missing one."""
    missing = [f"{p.frame!r}: {', '.join(s for s in p.signals if s not in names)}"
               for p in poses if not set(p.signals) <= set(names)]
    if missing:
        raise ConfigError(f"poses name signals the run does not have ({'; '.join(missing)})")
    return np.array([[names.index(s) for s in p.signals] for p in poses], dtype=int).reshape(len(poses), 6)


def ned_quaternion(roll_deg: np.ndarray, pitch_deg: np.ndarray, yaw_deg: np.ndarray) -> np.ndarray:
    """(..., 4) quaternions (x, y, z, w) of R = Rz(yaw) Ry(pitch) Rx(roll): forward-right-down body axes
    in NED."""
    r, p, y = (np.radians(a) / 2 for a in (roll_deg, pitch_deg, yaw_deg))
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.stack([sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy,
                     cr * cp * cy + sr * sp * sy], axis=-1)


def z_up(pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """pose (..., 6) = (north_ft, east_ft, down_ft, roll_deg, pitch_deg, yaw_deg) -> translation (..., 3)
    in ``world`` and quaternion (..., 4) (x, y, z, w) of the x-forward, y-left, z-up body axes in it."""
    q = ned_quaternion(pose[..., 3], pose[..., 4], pose[..., 5])
    q[..., :3] *= _Z_UP
    return pose[..., :3] * _Z_UP, q


class FrameTransforms:
    """The FrameTransform messages of `poses` over the signals `names`: for the first MAX_POSE_REPLICAS
    of the logged replicas (`replica_ids`, the run's numbers), one per tick, replica and pose."""

    def __init__(self, poses: Sequence[Pose], names: Sequence[str], replica_ids: np.ndarray):
        self._columns = pose_columns(poses, names)
        self._n_replicas = min(MAX_POSE_REPLICAS, len(replica_ids))
        self.child_frames = tuple(f"replica_{r}/{p.frame}" for r in replica_ids[:self._n_replicas].tolist()
                                  for p in poses)

    def encode(self, times_ns: Sequence[int], values: np.ndarray) -> list[bytes]:
        """Serialised messages for a block of ticks, in order tick, replica, pose: values is (ticks,
        signals, logged replicas), times_ns the ticks' sim times (the messages' timestamps)."""
        block = values[:, self._columns, :self._n_replicas].transpose(0, 3, 1, 2)  # (ticks, replicas, poses, 6)
        translation, rotation = z_up(block.reshape(len(times_ns), len(self.child_frames), 6))
        rows = np.concatenate([translation, rotation], axis=-1).tolist()
        msg = FrameTransform(parent_frame_id=WORLD_FRAME)
        out = []
        for t_ns, tick in zip(times_ns, rows):
            msg.timestamp.FromNanoseconds(t_ns)
            for child, (x, y, z, qx, qy, qz, qw) in zip(self.child_frames, tick):
                msg.child_frame_id = child
                msg.translation.x, msg.translation.y, msg.translation.z = x, y, z
                msg.rotation.x, msg.rotation.y, msg.rotation.z, msg.rotation.w = qx, qy, qz, qw
                out.append(msg.SerializeToString())
        return out
