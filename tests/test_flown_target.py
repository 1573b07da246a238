"""The JSBSim-flown target (`target = "jsbsim"`): the T-38 in seed 000's 3 g level left turn at 10,000 ft,
350 KCAS, starting where the prescribed target (800 ft ahead of the A4 pursuer) starts."""

import math

import numpy as np
import pytest

from simpilot.errors import SimulationError
from simpilot.vehicles.jsbsim import earth
from simpilot.vehicles.jsbsim.fdm import make_fdm
from simpilot.vehicles.jsbsim.earth import geodetic
from simpilot.vehicles.jsbsim.flown_target import SURFACES, FlownTarget
from simpilot.vehicles.jsbsim.target import PrescribedTarget
from simpilot.vehicles.jsbsim.trim import Condition, trim

CONDITION = Condition(10000.0, 350.0, 3.0, -1)
DT_S = 0.01


@pytest.fixture(scope="module")
def prescribed():
    return PrescribedTarget(trim(make_fdm("A4", DT_S), CONDITION, SURFACES), 800.0)


@pytest.fixture(scope="module")
def target(prescribed):
    t = FlownTarget(prescribed, CONDITION)
    yield t
    t.close()


def fly(target, seconds, prescribed=None):
    """Per tick: Nz, bank, altitude, true airspeed, ECEF position and velocity, Euler angles."""
    rows = []
    for _ in range(round(seconds / DT_S)):
        target.advance(DT_S)
        if prescribed is not None:
            prescribed.advance(DT_S)
        f = target.fdm
        position, velocity = target.ecef().reshape(2, 3)
        rows.append([f["accelerations/Nz"], f["attitude/phi-rad"], f["position/h-sl-ft"], f["velocities/vt-fps"],
                     *position, *velocity, *target.euler_rad()])
    return np.array(rows)


def test_geodetic_inverts_ecef():
    lat, lon, h = 0.6457718232379019, -1.3264502315156905, 10000.0
    assert np.allclose(geodetic(earth.ecef_ft(lat, lon, h)), (lat, lon, h), rtol=0, atol=1e-9)


def test_starts_at_the_prescribed_target(target, prescribed):
    target.reset()
    prescribed.reset()
    (p, v), (q, w) = target.ecef().reshape(2, 3), prescribed.ecef().reshape(2, 3)
    assert np.linalg.norm(p - q) < 1.0
    # the same velocity, so the same circle: the ground track is held, not the heading, which differs from
    # the prescribed target's (an A4's attitude) by the two aircraft's nose-to-track angles (~alpha sin phi)
    assert np.linalg.norm(v - w) < 0.01
    euler, prescribed_euler = target.euler_rad(), prescribed.euler_rad()
    assert abs(euler[0] - prescribed_euler[0]) < 0.01
    assert abs(euler[2] - prescribed_euler[2]) < 0.1


def test_holds_the_3g_turn_and_follows_the_prescribed_circle(target, prescribed):
    target.reset()
    prescribed.reset()
    trimmed = target.trim
    rows = []
    for _ in range(60):
        rows.append(fly(target, 1.0, prescribed))
        if len(rows) == 20:  # same circle, same rate: within a few tens of ft after 20 s
            assert np.linalg.norm(target.ecef()[:3] - prescribed.ecef()[:3]) < 25.0
    r = np.concatenate(rows)
    assert np.abs(r[:, 0] - 3.0).max() < 0.2
    assert np.degrees(np.abs(r[:, 1] - trimmed.state.phi)).max() < 1.0
    assert np.abs(r[:, 2] - CONDITION.altitude_ft).max() < 20.0
    assert np.abs(r[:, 3] - trimmed.true_airspeed_ft_s).max() < 3.0
    assert np.abs(np.diff(r[:, 12])).max() < 0.01  # yaw unwrapped, turning left
    assert r[-1, 12] < r[0, 12] - 7.0


def test_reset_repeats_the_flight_exactly(target):
    target.reset()
    first = fly(target, 10.0)
    target.reset()
    second = fly(target, 10.0)
    np.testing.assert_array_equal(first, second)


def test_substeps_apply_the_law_each_fdm_step(prescribed):
    t = FlownTarget(prescribed, CONDITION, dt_s=DT_S / 2, substeps=2)
    r = fly(t, 10.0)
    assert np.abs(r[:, 0] - 3.0).max() < 0.2
    assert np.abs(r[:, 2] - CONDITION.altitude_ft).max() < 20.0
    with pytest.raises(SimulationError, match="tick"):
        t.advance(DT_S / 2)


def test_parameters(target):
    p = target.parameters()
    assert p["kind"] == "jsbsim" and p["aircraft"] == "T38"
    assert "FGTrim" in p["trim_method"] and "fcs/elevator-cmd-norm" in p["trim_commands"]
    assert set(p["gains"]) >= {"bank_per_rad", "nz_per_g", "airspeed_per_ft_s"}


def test_a_stall_is_the_targets_error(prescribed):
    t = FlownTarget(prescribed, CONDITION)
    t._ref = (*t._ref[:2], 8.0, *t._ref[3:])  # command 8 g, beyond the T-38's lift at 350 KCAS
    t.gains["nz_integral_per_g_s"] = 1.0
    with pytest.raises(SimulationError, match=r"^target T38 at t = .* stalled"):
        fly(t, 30.0)


def test_a_crash_is_the_targets_error(prescribed):
    t = FlownTarget(prescribed, CONDITION)
    t._ref = (*t._ref[:3], -3000.0, t._ref[4])  # hold an altitude below the ground
    with pytest.raises(SimulationError, match=r"^target T38 at t = .* crashed"):
        fly(t, 60.0)


def test_a_nan_is_the_targets_error(target):
    target.reset()
    with pytest.raises(SimulationError, match=r"^target T38 at t = .* not finite"):
        target._check(math.nan, 3.0, 10000.0, 677.0, 0.18, 10000.0)
