"""The JSBSim pursuit (issue 11): trim, target, LOS geometry, the linearisation, the bad inputs, a short run."""

import dataclasses
import math

import numpy as np
import pytest

from simpilot.cli import main
from simpilot.errors import SimulationError
from simpilot.linear.model_file import match_eigenvalues
from simpilot.linear.statespace import zoh
from simpilot.vehicles import load_vehicle
from simpilot.vehicles.jsbsim import JsbsimVehicle, load_pursuit_file
from simpilot.vehicles.jsbsim import earth
from simpilot.vehicles.jsbsim.geometry import line_of_sight
from simpilot.vehicles.jsbsim.linearise import compare_fglinearization
from simpilot.vehicles.jsbsim.vehicle import DEG
from tests.conftest import ROOT

A4 = ROOT / "aircraft" / "a4_pursuit.toml"
TASK = ROOT / "tasks" / "a4_windup_turn.toml"
DT = 0.01


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle(A4, DT)


def fly(vehicle, seconds, stick=lambda t: np.zeros(3), n=1, names=("nz_g", "range_ft", "mu_deg", "lambda_deg")):
    vehicle.observe(names)
    vehicle.reset(np.random.default_rng(0), n)
    w = np.zeros((n, 0))
    out = []
    for k in range(int(round(seconds / DT))):
        u = np.tile(stick(k * DT), (n, 1))
        out.append(vehicle.outputs(u, w).copy())
        vehicle.advance(u, w)
    return np.array(out)


def test_trim_holds_the_condition(vehicle):
    """Seed 000 Sec. 3: 3 g level turn at 10,000 ft, 350 KCAS; Table B.1: bank -1.23 rad (left)."""
    t = vehicle.trim
    assert t.residual < 1e-7
    assert t.state.phi == pytest.approx(-math.acos(1 / 3))
    assert t.state.phi == pytest.approx(-1.23, abs=0.005)
    assert t.nz_g == pytest.approx(3.0, abs=0.2)
    g = 32.1  # the turn rate of a level 3 g turn at the trimmed airspeed
    assert t.turn_rate_rad_s == pytest.approx(-g * math.sqrt(8) / t.true_airspeed_ft_s, rel=0.01)
    # the hands-off pursuer and the prescribed target hold 3 g and ~800 ft over 20 s
    y = fly(vehicle, 20.0)
    assert np.all(np.abs(y[:, 0, 0] - 3.0) < 0.2)
    assert y[0, 0, 1] == pytest.approx(800.0, abs=1.0)
    assert np.all(np.abs(y[:, 0, 1] - 800.0) < 40.0)
    assert abs(y[0, 0, 2]) < 1e-9 and abs(y[0, 0, 3]) < 1e-9  # the reticle on the target at trim


def test_prescribed_target_flies_the_pursuers_circle(vehicle):
    """Appendix B: a steady rotation at the nominal rate, the range_ft chord ahead on the same circle."""
    target = vehicle.target_prescribed
    target.reset()
    p0, v0 = target.ecef().reshape(2, 3)
    s = vehicle.trim.state
    start = earth.ecef_ft(s.latitude_rad, s.longitude_rad, s.altitude_ft)
    assert np.linalg.norm(p0 - start) == pytest.approx(800.0, abs=0.5)
    assert np.linalg.norm(v0) == pytest.approx(vehicle.trim.true_airspeed_ft_s * math.cos(s.theta - math.atan2(s.w, s.u)),
                                              rel=2e-3)
    dt = 0.01  # its velocity is the derivative of its position
    target.advance(dt)
    p1, v1 = target.ecef().reshape(2, 3)
    np.testing.assert_allclose((p1 - p0) / dt, (v0 + v1) / 2, atol=1e-3)
    # a whole turn later: back where it started, but for ~3 ft: a track turning at Omega from local north on
    # the ellipsoid (as the trimmed pursuer's heading does) does not quite close, north turning with longitude
    target.advance(2 * math.pi / abs(target.omega) - dt)
    assert 0.5 < np.linalg.norm(target.ecef()[:3] - p0) < 5.0
    target.reset()


def test_prescribed_path_in_blocks_is_the_tick_by_tick_path(vehicle):
    """The path integrated ahead in blocks, its earth transforms on arrays and kept across resets, is the RK4
    path stepped tick by tick with scalar transforms, over block boundaries and after a change of step."""
    target = vehicle.target_prescribed

    def scalar(y):
        lat, lon, chi = y
        north, east, _ = earth.ned_from_ecef(lat, lon)
        return earth.ecef_ft(lat, lon, target.h0), target._speed * (math.cos(chi) * north + math.sin(chi) * east)

    for _ in range(2):  # the second on the path kept from the first
        target.reset()
        y = target._start
        for dt in [DT] * 250 + [DT / 2] * 30:
            target.advance(dt)
            y = target._integrate(y, dt)
            for got, want in zip(target.ecef().reshape(2, 3), scalar(y)):
                np.testing.assert_allclose(got, want, rtol=1e-12, atol=0)
            assert target.euler_rad()[2] == pytest.approx(y[2] + target._crab, rel=1e-12)
    target.reset()


def test_ecef_from_body_is_the_euler_rotation_times_the_local_frame_transposed():
    angles = np.random.default_rng(5).uniform(-math.pi, math.pi, (7, 5))
    want = [(earth.body_from_ned(*a[2:]) @ earth.ned_from_ecef(*a[:2])).T for a in angles]
    np.testing.assert_allclose(earth.ecef_from_body(angles), want, rtol=0, atol=1e-15)
    table = earth.trig_table(7)
    for _ in range(2):  # a table used again gives the same
        np.testing.assert_array_equal(earth.ecef_from_body(angles, table), earth.ecef_from_body(angles))


def test_the_replicas_geometry_on_arrays_is_the_scalar_geometry(vehicle):
    """Every replica's LOS outputs, from one rotation of the target's position and velocity per replica, against
    Appendix A's formed replica by replica with scalar earth transforms."""
    names = ("mu_deg", "lambda_deg", "mu_rate_deg_s", "lambda_rate_deg_s", "range_ft", "phi_deg", "nz_g")
    vehicle.observe(names)
    vehicle.reset(np.random.default_rng(0), 3)
    u, w = np.array([[0.3, 0.1, 0.0], [-0.2, 0.4, 0.1], [0.0, -0.3, -0.2]]), np.zeros((3, 0))
    for _ in range(150):
        vehicle.advance(u, w)
    y, r = vehicle.outputs(u, w), vehicle._read
    position, velocity = vehicle.target.ecef().reshape(2, 3)
    assert np.abs(y[:, :2]).max() > 1.0  # the replicas are off the target
    for i in range(3):
        lat, lon, phi, theta, psi = r[i, 3:8]
        c_be = earth.body_from_ned(phi, theta, psi) @ earth.ned_from_ecef(lat, lon)
        d = c_be @ (position - r[i, 0:3])
        d_rate = c_be @ velocity - r[i, 8:11] - np.cross(r[i, 11:14], d)
        mu, lam = -d[2] / d[0], d[1] / d[0]
        mu_rate, lam_rate = -(d_rate[2] + mu * d_rate[0]) / d[0], (d_rate[1] - lam * d_rate[0]) / d[0]
        want = [(mu - vehicle.reticle_rad[0]) * DEG, (lam - vehicle.reticle_rad[1]) * DEG, mu_rate * DEG,
                lam_rate * DEG, d[0]]
        np.testing.assert_allclose(y[i, :5], want, rtol=1e-12, atol=1e-12)
        assert y[i, 5] == phi * DEG and y[i, 6] == r[i, 17]  # read columns are copied, scaled


def test_line_of_sight_hand_cases():
    """Appendix A: mu = -Z_T / X_T (target above positive), lambda = Y_T / X_T (right positive), D = X_T."""
    mu, lam, d, _, _ = line_of_sight(np.array([1000.0, 20.0, -10.0]), np.zeros(3), np.zeros(3))
    assert (mu, lam, d) == (pytest.approx(0.01), pytest.approx(0.02), 1000.0)
    # a pitch rate moves the target down the sight at -Q; a roll rate turns lambda into mu (mu' = ... + P lambda)
    _, _, _, mu_rate, lam_rate = line_of_sight(np.array([1000.0, 0.0, 0.0]), np.zeros(3), np.array([0.0, 0.1, 0.0]))
    assert mu_rate == pytest.approx(-0.1) and lam_rate == pytest.approx(0.0)
    _, _, _, mu_rate, lam_rate = line_of_sight(np.array([1000.0, 20.0, 0.0]), np.zeros(3), np.array([0.1, 0.0, 0.0]))
    assert mu_rate == pytest.approx(0.1 * 0.02) and lam_rate == pytest.approx(0.0)
    # and mu into lambda (lambda' = ... - P mu): the displaced sight of the structural rule's step 5
    _, _, _, mu_rate, lam_rate = line_of_sight(np.array([1000.0, 0.0, -20.0]), np.zeros(3), np.array([0.1, 0.0, 0.0]))
    assert lam_rate == pytest.approx(-0.1 * 0.02) and mu_rate == pytest.approx(0.0)
    # the exact rates against finite differences of the definitions, and against Appendix A's first-order form
    rng = np.random.default_rng(3)
    for _ in range(20):
        d = np.array([800.0, 0.0, 0.0]) + rng.normal(0, 10, 3)
        v_rel, omega = rng.normal(0, 5, 3), rng.normal(0, 0.05, 3)
        mu, lam, D, mu_rate, lam_rate = line_of_sight(d, v_rel, omega)
        h = 1e-4
        d_next = d + h * (v_rel - np.cross(omega, d))
        mu2, lam2, *_ = line_of_sight(d_next, v_rel, omega)
        assert mu_rate == pytest.approx((mu2 - mu) / h, abs=1e-6) and lam_rate == pytest.approx((lam2 - lam) / h, abs=1e-6)
        P, Q, R = omega
        du, dv, dw = -v_rel  # U - U_T etc.
        appendix_mu = mu / D * du + dw / D - Q + P * lam
        appendix_lam = lam / D * du - dv / D - R - P * mu
        assert mu_rate - appendix_mu == pytest.approx(mu * (-Q * mu - R * lam), abs=1e-12)
        assert lam_rate - appendix_lam == pytest.approx(lam * (-Q * mu - R * lam), abs=1e-12)


def test_design_model_matches_the_nonlinear_response(vehicle):
    """The linearisation (central differences of the FDM and the LOS geometry) against the nonlinear aircraft's
    response to small stick doublets over the first 3 s, and its operating point against the trimmed outputs.
    The mismatch, ~1.6 % of the peak for mu and ~0.5 % for lambda, does not shrink with the amplitude
    (0.002-0.05 in): it is JSBSim's multistep integration at 100 Hz against the linear model's exact ZOH (with
    JSBSim's default rectangular Euler for the rotational states it was 5.8 %; fdm.ROTATIONAL_INTEGRATOR)."""
    model = vehicle.design_model()
    names = ("mu_deg", "lambda_deg", "mu_rate_deg_s", "lambda_rate_deg_s", "phi_deg", "airspeed_ft_s")
    rows = [model.system.output_names.index(n) for n in names]
    base = fly(vehicle, 3.0, names=names)[:, 0]
    assert model.operating_point["airspeed_ft_s"] == pytest.approx(base[0, 5], abs=1e-6)
    disc = zoh(model.system.A, model.system.B, DT)
    for col in (0, 1):
        def stick(t, col=col):
            u = np.zeros(3)
            u[col] = 0.05 if 0.5 <= t < 1.0 else -0.05 if 1.0 <= t < 1.5 else 0.0
            return u
        response = fly(vehicle, 3.0, stick, names=names)[:, 0] - base
        x, linear = np.zeros(model.system.A.shape[0]), []
        for k in range(len(response)):
            u = stick(k * DT)
            linear.append(model.system.C[rows] @ x + model.system.D[rows] @ u)
            x = disc.Phi @ x + disc.G_late @ u
        linear = np.array(linear)
        on_axis = 0 if col == 0 else 1  # mu to the elevator, lambda to the aileron
        scale = np.abs(linear[:, on_axis]).max()
        assert scale > 0.01
        assert np.abs(response[:, on_axis] - linear[:, on_axis]).max() < 0.03 * scale


def test_linearisation_agrees_with_fglinearization(vehicle):
    """JSBSim's FGLinearization and these central differences of the same FDM, straight and level."""
    theirs, ours = compare_fglinearization(vehicle)
    matched, reference = match_eigenvalues(ours, theirs)
    assert np.abs(matched - reference).max() < 1e-4
    assert np.min(reference.real) < -1.0  # the comparison sees the fast modes, not only the zeros


def test_same_seed_same_flight(vehicle):
    stick = lambda t: np.array([0.1 * math.sin(3 * t), 0.05 * math.cos(2 * t), 0.0])  # noqa: E731
    a, b = fly(vehicle, 2.0, stick, n=2), fly(vehicle, 2.0, stick, n=2)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a[:, 0], a[:, 1])  # replicas are independent FDMs


@pytest.mark.parametrize("change, message", [
    ({"limits": {"floor_ft": 20000.0}}, "ground contact"),
    ({"limits": {"max_calibrated_airspeed_kt": 300.0}}, "overspeed"),
    ({"limits": {"max_alpha_deg": 4.0}}, "stall: angle of attack"),
])
def test_limits_stop_the_run_naming_replica_and_cause(change, message):
    spec = load_pursuit_file(A4)
    spec = dataclasses.replace(spec, limits=dataclasses.replace(spec.limits, **change["limits"]))
    v = JsbsimVehicle(spec, DT)
    with pytest.raises(SimulationError, match=f"A4 replica 0 at t = 0.01 s: {message}"):
        fly(v, 0.05, n=2)


def test_the_commands_are_trim_plus_gain_times_the_stick_and_the_speed_law_clipped(vehicle):
    """command = trim + per_unit x stick in [-1, 1] and throttle = trim - K_V (V - V_trim) in [0, 1], the same on
    the replicas' tiled constants as on one row at a time, and what the FDMs are given."""
    spec, t = vehicle.spec, vehicle.trim
    trim = np.array([t.commands.get(c.property, 0.0) for c in spec.controls])
    gains = np.array([c.per_unit for c in spec.controls])
    stick = np.array([[0.0, 0.0, 0.0], [0.5, -0.3, 0.2], [100.0, 100.0, 100.0], [-100.0, -100.0, -100.0]])
    airspeed = t.true_airspeed_ft_s + np.array([0.0, 5.0, -1e4, 1e4])
    want = np.column_stack([np.clip(trim + gains * stick, -1.0, 1.0), np.clip(
        t.commands[vehicle.throttles[0]] - spec.speed_gain_per_ft_s * (airspeed - t.true_airspeed_ft_s), 0.0, 1.0)])
    assert 0.0 < want[1, -1] < 1.0 and np.all(np.abs(want[2:, :-1]) == 1.0) and set(want[2:, -1]) == {0.0, 1.0}
    vehicle.observe(["mu_deg"])
    vehicle.reset(np.random.default_rng(0), 4)
    np.testing.assert_array_equal(vehicle.commands(stick, airspeed), want)  # the replicas' tiled constants
    for i in range(4):
        np.testing.assert_array_equal(vehicle.commands(stick[i], airspeed[i]), want[i])
        np.testing.assert_array_equal(vehicle.stick_commands(stick[i]), np.clip(trim + gains * stick[i], -1.0, 1.0))
        assert vehicle.throttle_for(airspeed[i]) == want[i, -1]
    vehicle.advance(stick, np.zeros((4, 0)))  # the throttle from the airspeed at reset, the trimmed one
    fdm = vehicle._runs[1].__self__
    assert [fdm[c.property] for c in spec.controls] == pytest.approx(want[1, :-1], abs=1e-12)
    assert fdm[vehicle.throttles[0]] == pytest.approx(t.commands[vehicle.throttles[0]], abs=1e-6)


def test_nan_stops_the_run(vehicle):
    fly(vehicle, 0.02)
    vehicle._read[0, 9] = math.nan
    with pytest.raises(SimulationError, match="replica 0 .*not finite"):
        vehicle._check(vehicle._read)


def test_trim_failure_is_one_message():
    """JSBSim's F4N cannot hold 3 g at 350 KCAS on dry thrust (its afterburner engages above throttle 0.99, a
    thrust step the trim cannot balance on): the trim says so."""
    spec = dataclasses.replace(load_pursuit_file(A4), aircraft="F4N")
    with pytest.raises(SimulationError, match=r"trim failed: F4N cannot hold a 3 g level turn at 10000 ft, 350 KCAS \(acceleration 1.\d+ ft/s\^2 left.*throttle 0.99"):
        JsbsimVehicle(spec, DT)


def run_cli(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("edit, message", [
    (('aircraft = "A4"', 'aircraft = "A-4"'), "a4.toml: JSBSim has no aircraft 'A-4'; did you mean 'A4'?"),
    (('property = "fcs/elevator-cmd-norm"', 'property = "fcs/elevatr-cmd-norm"'),
     "[[jsbsim.controls]] delta_ep_in: JSBSim's A4 has no property 'fcs/elevatr-cmd-norm'"),
    (('elevator = "fcs/elevator-cmd-norm"', 'elevator = "fcs/elevator-cmd-nrom"'),
     "[jsbsim.fdm.surfaces] elevator: JSBSim's A4 has no property 'fcs/elevator-cmd-nrom'"),
    (('load_factor = 3.0', 'load_factor = 0.5'), "'load_factor' = 0.5 must be >= 1"),
    (('kind = "prescribed"', 'kind = "towed"'), "'kind' = 'towed' is not one of prescribed, jsbsim"),
    (('range_ft = 800.0', 'range_ft = 80000.0'), "does not fit on a turn of radius"),
    (('substeps = 1', 'substeps = 1\nrate = 3'), "unknown key 'rate'"),
])
def test_bad_aircraft_files_give_one_line(capsys, tmp_path, edit, message):
    text = A4.read_text().replace(*edit)
    assert text != A4.read_text()
    (tmp_path / "a4.toml").write_text(text)
    task = TASK.read_text().replace("../aircraft/a4_pursuit.toml", str(tmp_path / "a4.toml")).replace(
        '"reticle_filter.toml"', f'"{ROOT / "tasks" / "reticle_filter.toml"}"')
    (tmp_path / "task.toml").write_text(task)
    code, _, err = run_cli(capsys, "run", tmp_path / "task.toml", "--pilot", "none", "--duration", "21", "--no-log")
    assert code != 0
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_a_short_run_logs_scores_and_poses(capsys, tmp_path):
    """`simpilot run` on the JSBSim task, unchanged: scores printed, the log has both aircraft's poses."""
    log = tmp_path / "a4.mcap"
    code, out, err = run_cli(capsys, "run", TASK, "--pilot", "ocm", "--duration", "22", "--log", log)
    assert code == 0, err
    assert "mu_error_deg" in out
    from mcap.reader import make_reader
    with open(log, "rb") as f:
        summary = make_reader(f).get_summary()
    channels = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
    assert channels.get("/simpilot/poses") == "foxglove.FrameTransform"
    counts = summary.statistics.channel_message_counts
    poses = next(i for i, c in summary.channels.items() if c.topic == "/simpilot/poses")
    assert counts[poses] == 2 * 2200  # pursuer and target, every tick


def test_design_state_is_the_linear_models_state(vehicle):
    """At trim the replicas sit at x = 0; flown hands-off, the linear outputs at their state follow the
    exact ones (the LOS geometry's own nonlinearity is second order)."""
    names = ("mu_deg", "lambda_deg", "range_ft", "phi_deg")
    model = vehicle.design_model()
    rows = [model.system.output_names.index(n) for n in names]
    y0 = np.array([model.operating_point[n] for n in names])
    vehicle.observe(names)
    vehicle.reset(np.random.default_rng(0), 2)
    np.testing.assert_allclose(vehicle.design_state(), 0.0, atol=1e-6)
    u, w = np.tile([0.02, 0.01, 0.0], (2, 1)), np.zeros((2, 0))
    for _ in range(300):
        vehicle.advance(u, w)
    x = vehicle.design_state()
    assert np.abs(x[:, 9:]).max() > 1.0 and np.abs(x[:, 6:9]).max() > 0.002  # it has moved off trim
    exact = vehicle.outputs(u, w)
    assert np.abs(exact[:, :2]).max() > 0.2
    scale = np.abs(exact[:, :2]).max()  # second order in the excursion: 0.011 deg at 0.65 deg
    assert np.all(np.abs(y0 + x @ model.system.C[rows].T - exact) <= [0.03 * scale, 0.03 * scale, 0.2, 0.01])


def test_nonlinear_gap_rows():
    """compare nonlinear-gap's rows on a small case: the crossover pilot, 2 replicas, a 20 s window."""
    from simpilot.comparisons.nonlinear_gap import case_rows

    rows = {r.score: r for r in case_rows(TASK, "crossover", "crossover", {"task.measurement_s": 20.0}, 2, 0)}
    assert {r.target for r in rows.values()} == {"prescribed"}
    lam = rows["lambda_deg"]  # the rotating earth's forcing: a third of the crossover's lambda variance
    assert 0.3 * lam.continuous < lam.earth < 0.8 * lam.continuous and lam.verdict is not None
    mu = rows["mu_error_deg"]
    assert mu.low <= mu.nonlinear <= mu.high and mu.drift < 0.5 * mu.nonlinear and mu.los_error < mu.nonlinear
    assert mu.discrete == pytest.approx(mu.continuous, rel=0.02)
    # the same seeds fly the same reticle: the crossover's elevation transfers (0.99 of the linearised, 8 replicas)
    assert mu.linearised == pytest.approx(mu.nonlinear, rel=0.1)


def _closed_loop_50_digits(f, Y, displays, w: float, g: np.ndarray) -> list:
    """[signals; controls] of [jwI - A, -B(w); -Y C_e, I - Y D_e(w)] [x; u] = [g; 0] solved in 50-digit arithmetic."""
    import mpmath as mp

    with mp.workdps(50):
        n, n_u = f.A.shape[0], f.B_u.shape[1]
        lag = mp.exp(-1j * mp.mpf(w) * f.delay_s)
        B = mp.matrix(f.B_u.tolist()) + mp.matrix(f.B_z.tolist()) * lag
        D = mp.matrix(f.D_u.tolist()) + mp.matrix(f.D_z.tolist()) * lag
        C, Ym = mp.matrix(f.C_v.tolist()), mp.matrix(Y.tolist())
        K = mp.zeros(n + n_u, n + n_u)
        YC = Ym * mp.matrix([[C[i, j] for j in range(n)] for i in displays])
        YD = Ym * mp.matrix([[D[i, j] for j in range(n_u)] for i in displays])
        for i in range(n):
            for j in range(n):
                K[i, j] = (1j * mp.mpf(w) if i == j else 0) - f.A[i, j]
            for j in range(n_u):
                K[i, n + j] = -B[i, j]
        for i in range(n_u):
            for j in range(n):
                K[n + i, j] = -YC[i, j]
            for j in range(n_u):
                K[n + i, n + j] = (1 if i == j else 0) - YD[i, j]
        sol = mp.lu_solve(K, mp.matrix([complex(z) for z in g] + [0] * (n + n_u - len(g))))
        x, u = mp.matrix([sol[i] for i in range(n)]), mp.matrix([sol[n + i] for i in range(n_u)])
        s = C * x + D * u
        return [complex(s[i]) for i in range(s.rows)] + [complex(u[i]) for i in range(n_u)]


def test_the_forcing_at_the_undamped_heading_mode_is_the_closed_loops_steady_state():
    """The rotating earth forces the A-4's design model at its turn rate, on its undamped heading mode (poles
    +-j 0.134 rad/s, where the open loop's (jwI - A)^-1 has condition 2e18), and at 0 with its free integrators.
    The prediction's forcing part is the closed loop's steady state to rounding (a 50-digit solve of the same
    equations: through the open loop it was off by up to 2e-3), and what the design model flown as a linear
    vehicle does with the reticle still, the crossover pilot adding no remnant (the window's RMS of the line)."""
    from simpilot.closed_loop import FORCING_DC_RAD_S, FrequencyLoop
    from simpilot.comparisons.nonlinear_gap import STILL, _fly
    from simpilot.prediction import forcing_mean_squares
    from simpilot.task import load_task

    still = load_task(TASK, "filtered_noise", overrides={"disturbance.intensity": STILL})
    f = still.plant.frequency_model
    omega = [forcing.omega_rad_s for forcing in still.plant.vehicle.forcing]
    assert np.min(np.abs(np.abs(np.linalg.eigvals(f.A).imag) - max(omega))) < 1e-9
    pilot = still.make_pilot("crossover")
    loop = FrequencyLoop(still.plant, pilot.displays, pilot.describing_function)
    for forcing, response in loop.forcing_responses():
        w = max(forcing.omega_rad_s, FORCING_DC_RAD_S)
        Y = pilot.describing_function(np.array([w]))[0]
        exact = _closed_loop_50_digits(f, Y, loop.display_rows(pilot.displays), w, forcing.amplitude)
        np.testing.assert_allclose(response, exact, rtol=1e-11, atol=1e-13 * np.max(np.abs(exact)))
    predicted = forcing_mean_squares(still.plant, pilot.displays, pilot.describing_function)
    flown, _ = _fly(still, pilot, 1, 0, linearised=True)
    assert flown["lambda_deg"][0] == pytest.approx(np.sqrt(predicted["lambda_deg"]), rel=0.03)
    assert flown["mu_error_deg"][0] == pytest.approx(np.sqrt(predicted["mu_error_deg"]), rel=0.1)


def test_run_warns_when_far_from_its_pilots_prediction(capsys):
    """The OCM with motor noise of the control variances leaves the A-4's lateral loop inert: the rotating earth
    drives lambda to many times its prediction over the task's window (at the baseline the scores stay within
    15 %: `compare nonlinear-gap`), and `run` says so."""
    code, out, err = run_cli(capsys, "run", TASK, "--pilot", "ocm", "--variant", "motor_noise_control", "--no-log")
    assert code == 0 and "warning: lambda_deg" in err and "times the ocm pilot's prediction" in err
    assert "warning: delta_ep_in" not in err
