"""The JSBSim vehicle: one nonlinear FDM per replica pursuing a target, seen through the gunsight.

Each replica's FDM starts at the trimmed turn (`trim`) and steps `substeps` times per loop tick with the
pilot's stick held: command = trim command + gain x stick (inches), clipped to JSBSim's [-1, 1]; the
throttle holds airspeed by throttle = trim - K_V (V - V_trim), clipped to [0, 1] (the study's pilot holds
airspeed; seed 000 Sec. 3). The target (`target`) is the same for every replica. The displayed errors
(`geometry`, seed 000 Appendix A) are those of a reticle fixed in the body axes where the target sits at
trim, so they are 0 at the operating point, as the linear F-14 model's perturbations are.

A tick works on arrays over the replicas: the commands are written and the states read through the JSBSim
property nodes taken at reset, and the geometry rotates the target's ECEF position and velocity relative to
every replica's into its body axes by one C_be per replica (`earth.ecef_from_body`). The outputs are then an
affine map of the sight's features (`geometry.sight_features`), the states read and the throttle: one product
per tick (`_output_map`).

A NaN, ground contact, overspeed or stall of any replica stops the run with one SimulationError naming
the replica and the cause.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ...blocks import Pose
from ...errors import SimulationError
from ...plant import VehicleModel
from ...signals import Signal
from . import earth
from .fdm import check_properties, make_fdm, set_state, start_engines, throttles
from .geometry import LOS_OF_FEATURES, N_FEATURES, sight_features
from .target import PrescribedTarget, Target
from .trim import Condition, trim

DEG = 180.0 / math.pi


@dataclass(frozen=True)
class ControlGain:
    """A pilot input (stick or pedal, in inches) driving a JSBSim command: command = trim + per_unit x input."""

    signal: Signal
    property: str
    per_unit: float


@dataclass(frozen=True)
class Limits:
    """What ends a run: below `floor_ft` above the ground, above `max_calibrated_airspeed_kt` or `max_mach`,
    angle of attack beyond `max_alpha_deg`."""

    floor_ft: float
    max_calibrated_airspeed_kt: float
    max_mach: float
    max_alpha_deg: float


@dataclass(frozen=True)
class PursuitSpec:
    """Everything a JSBSim pursuit file gives (`reading.load_pursuit_file`)."""

    name: str
    source: str
    path: str
    aircraft: str
    condition: Condition
    range_ft: float
    substeps: int
    surfaces: tuple[str, str, str]  # elevator, aileron, rudder command properties
    controls: tuple[ControlGain, ...]
    speed_gain_per_ft_s: float
    limits: Limits
    target: str                     # "prescribed" or "jsbsim"
    target_aircraft: str


#: the properties every replica reads after each tick, in this order
READ = ("position/ecef-x-ft", "position/ecef-y-ft", "position/ecef-z-ft", "position/lat-geod-rad",
        "position/long-gc-rad", "attitude/phi-rad", "attitude/theta-rad", "attitude/psi-rad",
        "velocities/u-fps", "velocities/v-fps", "velocities/w-fps",
        "velocities/p-rad_sec", "velocities/q-rad_sec", "velocities/r-rad_sec",
        "velocities/vt-fps", "aero/alpha-rad", "aero/beta-rad", "accelerations/Nz",
        "position/h-sl-ft", "position/h-agl-ft", "velocities/vc-kts", "velocities/mach")
_I = {name.split("/")[1]: i for i, name in enumerate(READ)}

#: the vehicle's outputs: name, unit, description
OUTPUTS = (
    ("mu_deg", "deg", "elevation LOS error from the reticle, positive target above (Appendix A mu - mu_trim)"),
    ("lambda_deg", "deg", "azimuth LOS error from the reticle, positive target right (Appendix A lambda - lambda_trim)"),
    ("mu_rate_deg_s", "deg/s", "rate of the elevation LOS error"),
    ("lambda_rate_deg_s", "deg/s", "rate of the azimuth LOS error"),
    ("range_ft", "ft", "target's distance along the pursuer's body x-axis (Appendix A D)"),
    ("airspeed_ft_s", "ft/s", "true airspeed"),
    ("alpha_deg", "deg", "angle of attack"),
    ("beta_deg", "deg", "sideslip angle"),
    ("nz_g", "g", "body normal load factor (JSBSim accelerations/Nz)"),
    ("p_deg_s", "deg/s", "roll rate"),
    ("q_deg_s", "deg/s", "pitch rate"),
    ("r_deg_s", "deg/s", "yaw rate"),
    ("phi_deg", "deg", "bank angle"),
    ("theta_deg", "deg", "pitch attitude"),
    ("altitude_ft", "ft", "altitude above sea level"),
    ("throttle_norm", "1", "throttle command of the speed law, held over the next tick"),
)
#: the outputs of the line of sight: output -> (column of `geometry.LOS_OF_FEATURES`: mu, lambda, D, mu', lambda'
#: in rad and ft, scale)
LOS_OUTPUTS = {"mu_deg": (0, DEG), "lambda_deg": (1, DEG), "mu_rate_deg_s": (3, DEG), "lambda_rate_deg_s": (4, DEG),
               "range_ft": (2, 1.0)}
#: the outputs that are READ columns: output -> (READ column, scale)
READ_OUTPUTS = {"airspeed_ft_s": ("vt-fps", 1.0), "alpha_deg": ("alpha-rad", DEG), "beta_deg": ("beta-rad", DEG),
                "nz_g": ("Nz", 1.0), "p_deg_s": ("p-rad_sec", DEG), "q_deg_s": ("q-rad_sec", DEG),
                "r_deg_s": ("r-rad_sec", DEG), "phi_deg": ("phi-rad", DEG), "theta_deg": ("theta-rad", DEG),
                "altitude_ft": ("h-sl-ft", 1.0)}
_COLUMN = {name: i for i, (name, _, _) in enumerate(OUTPUTS)}
#: a tick's features, of which the outputs are an affine map: the sight's, the READ columns, the throttle, 1
_F_READ = slice(N_FEATURES, N_FEATURES + len(READ))
_F_THROTTLE, _F_ONE = N_FEATURES + len(READ), N_FEATURES + len(READ) + 1
POSE_SIGNALS = tuple((f"{body}_{axis}", unit, f"{body}'s {what} (3-D viewing; local frame at the pursuer's start)")
                     for body in ("pursuer", "target")
                     for axis, unit, what in (("north_ft", "ft", "north position"), ("east_ft", "ft", "east position"),
                                              ("down_ft", "ft", "down position"), ("roll_deg", "deg", "roll angle"),
                                              ("pitch_deg", "deg", "pitch angle"), ("yaw_deg", "deg", "heading")))


#: a limit the vehicle does not have, in `JsbsimVehicle._check` (finite, so that an infinite state fails)
NO_LIMIT = 1e300


def make_target(spec: PursuitSpec, prescribed: PrescribedTarget, dt_s: float) -> Target:
    """The target flown: the prescribed one, or the JSBSim aircraft flown by its own law from its start."""
    if spec.target == "prescribed":
        return prescribed
    from .flown_target import FlownTarget
    return FlownTarget(prescribed, spec.condition, spec.target_aircraft, dt_s / spec.substeps, spec.substeps)


class JsbsimVehicle:
    """Replicas of a JSBSim aircraft in the pursuit of `PursuitSpec`, all starting at its trimmed turn."""

    linear = False

    def __init__(self, spec: PursuitSpec, dt_s: float):
        self.spec, self.dt = spec, dt_s
        self.name = spec.name
        self.fdm_dt_s = dt_s / spec.substeps
        self._design_fdm = make_fdm(spec.aircraft, self.fdm_dt_s)
        check_properties(self._design_fdm, {
            **{f"{spec.path}: [jsbsim.fdm.surfaces] {k}": p for k, p in zip(("elevator", "aileron", "rudder"), spec.surfaces)},
            **{f"{spec.path}: [[jsbsim.controls]] {c.signal.name}": c.property for c in spec.controls}})
        self.trim = trim(self._design_fdm, spec.condition, spec.surfaces)
        self.target_prescribed = PrescribedTarget(self.trim, spec.range_ft)  # the geometry pilots are designed on
        self.target = make_target(spec, self.target_prescribed, dt_s)
        self.input_signals: tuple[Signal, ...] = tuple(c.signal for c in spec.controls)
        self.exogenous_signals: tuple[Signal, ...] = ()
        commands = tuple((f"{c.property.split('/')[-1].replace('-', '_')}", "1", f"JSBSim {c.property}")
                         for c in spec.controls)
        self.output_signals = tuple(Signal(*o) for o in (*OUTPUTS, *commands, *POSE_SIGNALS))
        self.poses = (Pose("pursuer", tuple(n for n, _, _ in POSE_SIGNALS[:6])),
                      Pose("target", tuple(n for n, _, _ in POSE_SIGNALS[6:])))
        self._engines = throttles(self._design_fdm)
        s = self.trim.state
        trimmed = self._read_design()[0]
        self._reference = (trimmed[0:3], earth.ned_from_ecef(s.latitude_rad, s.longitude_rad))  # the start, in ECEF
        self._altitude0 = trimmed[_I["h-sl-ft"]]
        self._throttle0 = self.trim.commands[self._engines[0]]
        self._gains = np.array([c.per_unit for c in spec.controls])
        m = len(spec.controls)
        # the commands (`commands`), the controls' then the throttle's: at trim, per unit input, the input at trim
        # and their ranges
        self._command_law = np.array([
            [*(self.trim.commands.get(c.property, 0.0) for c in spec.controls), self._throttle0],
            [*self._gains, -spec.speed_gain_per_ft_s], [*np.zeros(m), self.trim.true_airspeed_ft_s],
            [*np.full(m, -1.0), 0.0], np.ones(m + 1)])
        # a value per property written: the controls' commands, then the throttle to every engine
        self._written = np.concatenate([np.arange(m), np.full(len(self._engines), m)])
        self._runs: list = []     # every replica's fdm.run, and the property nodes' setters and getters
        self._setters: list = []
        self._getters: list = []
        self._y = np.zeros((0, len(self.output_signals)))
        lim, a = spec.limits, spec.limits.max_alpha_deg / DEG
        # every READ column must be finite; these must also lie within their limits
        self._limits = np.array([np.full(len(READ), -NO_LIMIT), np.full(len(READ), NO_LIMIT)])  # lower, upper
        for name, lo, hi in (("h-agl-ft", lim.floor_ft, NO_LIMIT),
                             ("vc-kts", -NO_LIMIT, lim.max_calibrated_airspeed_kt),
                             ("mach", -NO_LIMIT, lim.max_mach), ("alpha-rad", -a, a)):
            self._limits[:, _I[name]] = lo, hi
        self._tile(1)
        self._model: VehicleModel | None = None
        self.target.reset()
        features = np.empty((1, N_FEATURES))
        self._sight(trimmed[None], features)
        mu0, lambda0 = (features @ LOS_OF_FEATURES)[0, :2]
        self.reticle_rad = (float(mu0), float(lambda0))  # where the target sits at trim (rad)
        self._map = self._output_map()
        self._tile(0)
        self.observe([sig.name for sig in self.output_signals])

    # ---------------------------------------------------------------- lifecycle
    def observe(self, names: Sequence[str]) -> None:
        index = {sig.name: i for i, sig in enumerate(self.output_signals)}
        missing = [n for n in names if n not in index]
        if missing:
            raise SimulationError(f"vehicle {self.name!r} has no outputs {missing}")
        self._observed = np.array([index[n] for n in names], dtype=int)
        first_command, first_pose = len(OUTPUTS), len(OUTPUTS) + len(self.spec.controls)
        self._commands_observed = bool(np.any((self._observed >= first_command) & (self._observed < first_pose)))
        self._poses_observed = bool(np.any(self._observed >= first_pose))  # computed only when asked for
        self._map_observed = np.ascontiguousarray(self._map[:, self._observed])
        self._throttle_observed = bool(np.any(self._observed == _COLUMN["throttle_norm"]))
        self._read_observed = bool(np.any(self._map_observed[_F_READ]))
        if len(self._features):  # replicas flying: their outputs now, as observed
            self._set_outputs(self._read)
        else:
            self._y_observed = self._y.take(self._observed, axis=1)

    def reset(self, rng: np.random.Generator, n_replicas: int) -> None:
        """Fresh FDMs at the trimmed state, and the property nodes every tick writes and reads, replica after replica.
        An FDM flown before is not reused: JSBSim's reset_to_initial_conditions puts the rotational integrators back
        to Euler, keeps the gear's state, and keeps the initial-condition object, whose setters start from its last
        values (a ~1e-12 ft/s wind is left in it), so a reset FDM leaves a fresh one's run in the last bits (JSBSim
        1.3.3; found exact only with a sequence of internals that this vehicle does not rely on)."""
        fdms = []
        for _ in range(n_replicas):
            fdm = make_fdm(self.spec.aircraft, self.fdm_dt_s)
            set_state(fdm, self.trim.state, self.trim.commands)
            start_engines(fdm)
            set_state(fdm, self.trim.state, self.trim.commands)
            fdms.append(fdm)
        managers = [fdm.get_property_manager() for fdm in fdms]
        written = (*(c.property for c in self.spec.controls), *self._engines)
        self._runs = [fdm.run for fdm in fdms]
        self._setters = [pm.get_node(p, True).set_double_value for pm in managers for p in written]
        self._getters = [pm.get_node(p, False).get_double_value for pm in managers for p in READ]
        self.target.reset()
        self._t_s = 0.0
        self._tile(n_replicas)
        self._read = self._get_properties()
        self._set_outputs(self._read)

    def _tile(self, n: int) -> None:
        """The buffers of n replicas' ticks, and the constants of their arithmetic repeated for each (numpy's
        operations on arrays of one shape are the faster: 0.45 us against 1.2 us broadcast, at 1 replica)."""
        self._features = np.zeros((n, _F_ONE + 1))
        self._features[:, _F_ONE] = 1.0
        self._pursuer = np.zeros((n, 6))  # the pursuers' ECEF positions, and zero velocities
        self._trig = earth.trig_table(n)
        self._command_laws = tuple(np.repeat(self._command_law[:, None], n, axis=1))
        self._limits_tiled = tuple(np.repeat(self._limits[:, None], n, axis=1))

    def close(self) -> None:
        """The replicas' FDMs are released."""
        self._runs, self._setters, self._getters = [], [], []
        self._tile(0)

    @property
    def throttles(self) -> tuple[str, ...]:
        """The throttle command of every engine (the speed law sets them all)."""
        return self._engines

    # ---------------------------------------------------------------- stepping
    def outputs(self, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        if self._commands_observed:
            self._y[:, len(OUTPUTS):len(OUTPUTS) + len(self._gains)] = self.stick_commands(u)
            return self._y.take(self._observed, axis=1)
        return self._y_observed

    def advance(self, u: np.ndarray, w: np.ndarray) -> None:
        self._set_commands(self.commands(u, self._read[:, _I["vt-fps"]]))
        self._run_fdms()
        self._read = self._get_properties()
        self.target.advance(self.dt)
        self._t_s += self.dt
        self._check(self._read)
        self._set_outputs(self._read)

    def _set_commands(self, commands: np.ndarray) -> None:
        """Every replica's `commands` (n, m + 1) written to JSBSim, the throttle to every engine."""
        for set_value, value in zip(self._setters, commands.take(self._written, axis=1).ravel().tolist()):
            set_value(value)

    def _run_fdms(self) -> None:
        """Every replica's FDM over the tick: `substeps` steps."""
        substeps = range(self.spec.substeps)
        for run in self._runs:
            for _ in substeps:
                run()

    def _get_properties(self) -> np.ndarray:
        """Every replica's READ properties now, (n_replicas, len(READ))."""
        values = [get() for get in self._getters]
        return np.fromiter(values, float, len(values)).reshape(len(self._runs), len(READ))

    def commands(self, stick: np.ndarray, airspeed_ft_s: np.ndarray) -> np.ndarray:
        """The JSBSim commands of pilot inputs (..., m) and of airspeeds (...) side by side, (..., m + 1): trim +
        gain x input, clipped to [-1, 1], and the speed law's throttle, trim - K_V (V - V_trim), clipped to [0, 1]
        (held over the tick after the airspeed's)."""
        m = len(self._gains)
        x = np.empty((*np.shape(stick)[:-1], m + 1))
        x[..., :m] = stick
        x[..., m] = airspeed_ft_s
        tiled = self._command_laws
        trim, slope, at, low, high = tiled if tiled[0].shape == x.shape else self._command_law
        return np.minimum(np.maximum(trim + slope * (x - at), low), high)

    def stick_commands(self, stick: np.ndarray) -> np.ndarray:
        """The JSBSim commands of pilot inputs (..., m) (`commands`)."""
        return self.commands(stick, self.trim.true_airspeed_ft_s)[..., :-1]

    def throttle_for(self, airspeed_ft_s: np.ndarray) -> np.ndarray:
        """The speed law's throttle at airspeeds (...) (`commands`)."""
        airspeed_ft_s = np.asarray(airspeed_ft_s, float)
        return self.commands(np.zeros((*airspeed_ft_s.shape, len(self._gains))), airspeed_ft_s)[..., -1]

    def _check(self, r: np.ndarray) -> None:
        """One SimulationError for the first replica that is not finite, low, fast or stalled: every READ column
        within its limits, which a NaN or an infinite value is not."""
        lower, upper = self._limits_tiled if self._limits_tiled[0].shape == r.shape else self._limits
        within = (r >= lower) & (r <= upper)  # False for a NaN, and for an infinite value (NO_LIMIT is finite)
        if np.count_nonzero(within) == within.size:
            return
        lim = self.spec.limits
        i = int(np.argmin(within.all(axis=1)))
        h, vc, mach, alpha = r[i, _I["h-agl-ft"]], r[i, _I["vc-kts"]], r[i, _I["mach"]], abs(r[i, _I["alpha-rad"]]) * DEG
        if not np.isfinite(r[i]).all():
            why = "JSBSim's state is not finite (NaN)"
        elif h < lim.floor_ft:
            why = f"ground contact: {h:.0f} ft above the ground, below the floor of {lim.floor_ft:g} ft"
        elif vc > lim.max_calibrated_airspeed_kt:
            why = f"overspeed: {vc:.0f} KCAS above the limit of {lim.max_calibrated_airspeed_kt:g}"
        elif mach > lim.max_mach:
            why = f"overspeed: Mach {mach:.2f} above {lim.max_mach:g}"
        else:
            why = f"stall: angle of attack {alpha:.1f} deg beyond {lim.max_alpha_deg:g} deg"
        raise SimulationError(f"{self.spec.aircraft} replica {i} at t = {self._t_s:.2f} s: {why}")

    # ---------------------------------------------------------------- geometry
    def _read_design(self) -> np.ndarray:
        pm = self._design_fdm.get_property_manager()
        return np.array([[pm.get_node(p, False).get_double_value() for p in READ]])

    def _sight(self, r: np.ndarray, out: np.ndarray) -> None:
        """The sight's features (`geometry.sight_features`) of the replicas' READ columns r into out[:, :N_FEATURES].
        The target's ECEF position relative to the pursuer and its velocity are rotated together into the body
        axes, [d; V_T] = [p_T - p; V_T,e] C_be', one C_be per replica, and the pursuer's velocity V taken away."""
        pursuer = self._pursuer
        pursuer[:, :3] = r[:, 0:3]
        relative = (self.target.ecef() - pursuer).reshape(len(r), 2, 3) @ earth.ecef_from_body(r[:, 3:8], self._trig)
        relative[:, 1] -= r[:, 8:11]
        sight_features(relative, r[:, 11:14], out)

    def _output_map(self) -> np.ndarray:
        """The outputs of a tick's features (`_F_READ`, ...): (features, outputs), the line of sight's from the
        reticle (`LOS_OUTPUTS`), the READ columns scaled (`READ_OUTPUTS`), the throttle; the commands' and the
        poses' columns 0 (`outputs` and `_set_outputs` fill them when they are observed)."""
        M = np.zeros((_F_ONE + 1, len(self.output_signals)))
        reticle = np.array([*self.reticle_rad, 0.0, 0.0, 0.0])  # in LOS_OF_FEATURES's columns
        for name, (column, scale) in LOS_OUTPUTS.items():
            M[:N_FEATURES, _COLUMN[name]] = LOS_OF_FEATURES[:, column] * scale
            M[_F_ONE, _COLUMN[name]] = -reticle[column] * scale
        for name, (read, scale) in READ_OUTPUTS.items():
            M[_F_READ.start + _I[read], _COLUMN[name]] = scale
        M[_F_THROTTLE, _COLUMN["throttle_norm"]] = 1.0
        return M

    def _set_outputs(self, r: np.ndarray) -> None:
        """The observed outputs at the replicas' READ columns `r`, and every output when commands or poses are
        observed (the commands' columns are filled by `outputs`)."""
        f = self._features
        self._sight(r, f)
        if self._read_observed:
            f[:, _F_READ] = r
        if self._throttle_observed:
            f[:, _F_THROTTLE] = self.throttle_for(r[:, _I["vt-fps"]])
        if not (self._commands_observed or self._poses_observed):
            self._y_observed = f @ self._map_observed
            return
        y = f @ self._map
        if self._poses_observed:
            k = len(OUTPUTS) + len(self._gains)
            origin, c_ref = self._reference
            y[:, k:k + 3] = (r[:, 0:3] - origin) @ c_ref.T
            y[:, k + 3:k + 6] = r[:, 5:8] * DEG
            y[:, k + 6:k + 9] = c_ref @ (self.target.ecef()[:3] - origin)
            y[:, k + 9:k + 12] = self.target.euler_rad() * DEG
        self._y, self._y_observed = y, y.take(self._observed, axis=1)

    # ---------------------------------------------------------------- models
    def design_state(self) -> np.ndarray:
        """Every replica's state now in the design model's coordinates (`linearise.STATES`): perturbations from
        trim, heading and position in the frame turning at the nominal rate about the trimmed circle's centre.
        The position is taken on the ellipsoid as the model's flat frame would see it (north = dlat (R_M + h0),
        east = dlon (R_N + h0) cos lat0, down = h0 - h), so the earth's curvature is not read as a state
        error; the heading is JSBSim's, to local north; (n_replicas, 12)."""
        r, s, omega = self._read, self.trim.state, self.trim.turn_rate_rad_s
        r_m, r_n = earth.radii_ft(s.latitude_rad)
        north = (r[:, _I["lat-geod-rad"]] - s.latitude_rad) * (r_m + s.altitude_ft)
        east = (r[:, _I["long-gc-rad"]] - s.longitude_rad) * (r_n + s.altitude_ft) * math.cos(s.latitude_rad)
        a = -omega * self._t_s  # Rz(-Omega t) about the centre
        centre = self.target_prescribed.centre_ne if omega else np.zeros(2)
        ne = np.stack([north, east], axis=1) - centre
        turned = centre + ne @ np.array([[math.cos(a), math.sin(a)], [-math.sin(a), math.cos(a)]])
        heading = np.angle(np.exp(1j * (r[:, 7] - s.psi - omega * self._t_s)))
        x = np.empty((r.shape[0], 12))
        x[:, 0:3] = r[:, 8:11] - (s.u, s.v, s.w)
        x[:, 3:6] = r[:, 11:14] - (s.p, s.q, s.r)
        x[:, 6], x[:, 7], x[:, 8] = r[:, 5] - s.phi, r[:, 6] - s.theta, heading
        x[:, 9:11], x[:, 11] = turned, self._altitude0 - r[:, _I["h-sl-ft"]]
        return x

    def design_model(self) -> VehicleModel:
        if self._model is None:
            from .linearise import design_model
            self._model = design_model(self)
        return self._model

    def parameters(self) -> dict:
        t = self.trim
        return {"kind": "jsbsim", "aircraft": self.spec.aircraft, "file": self.spec.path, "source": self.spec.source,
                "fdm_dt_s": self.fdm_dt_s, "trim": {"method": t.method, "residual": t.residual, "nz_g": t.nz_g,
                                                     "alpha_deg": t.alpha_deg, "beta_deg": t.beta_deg,
                                                     "true_airspeed_ft_s": t.true_airspeed_ft_s,
                                                     "turn_rate_rad_s": t.turn_rate_rad_s, "commands": t.commands,
                                                     "state": t.state.__dict__},
                "reticle_rad": {"mu": self.reticle_rad[0], "lambda": self.reticle_rad[1]},
                "target": self.target.parameters()}
