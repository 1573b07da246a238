"""The JSBSim vehicle: one nonlinear FDM per replica pursuing a target, seen through the gunsight.

Each replica's FDM starts at the trimmed turn (`trim`) and steps `substeps` times per loop tick with the
pilot's stick held: command = trim command + gain x stick (inches), clipped to JSBSim's [-1, 1]; the
throttle holds airspeed by throttle = trim - K_V (V - V_trim), clipped to [0, 1] (the study's pilot holds
airspeed; seed 000 Sec. 3). The target (`target`) is the same for every replica. The displayed errors
(`geometry`, seed 000 Appendix A) are those of a reticle fixed in the body axes where the target sits at
trim, so they are 0 at the operating point, as the linear F-14 model's perturbations are.

A tick works on arrays over the replicas: the commands are written and the states read through the JSBSim
property nodes taken at reset, and the geometry rotates the target's ECEF position and velocity into every
replica's body axes by one C_be per replica (`earth.body_from_ecef`); the outputs are formed once per tick.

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
from ...signals import Signal, column_index
from . import earth
from .fdm import check_properties, make_fdm, set_state, start_engines, throttles
from .geometry import line_of_sight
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
#: the outputs of the line of sight: output -> (column of `geometry.line_of_sight`'s mu, lambda, D, mu', lambda'
#: in rad and ft, scale)
LOS_OUTPUTS = {"mu_deg": (0, DEG), "lambda_deg": (1, DEG), "mu_rate_deg_s": (3, DEG), "lambda_rate_deg_s": (4, DEG),
               "range_ft": (2, 1.0)}
#: the outputs that are READ columns: output -> (READ column, scale)
READ_OUTPUTS = {"airspeed_ft_s": ("vt-fps", 1.0), "alpha_deg": ("alpha-rad", DEG), "beta_deg": ("beta-rad", DEG),
                "nz_g": ("Nz", 1.0), "p_deg_s": ("p-rad_sec", DEG), "q_deg_s": ("q-rad_sec", DEG),
                "r_deg_s": ("r-rad_sec", DEG), "phi_deg": ("phi-rad", DEG), "theta_deg": ("theta-rad", DEG),
                "altitude_ft": ("h-sl-ft", 1.0)}
_COLUMN = {name: i for i, (name, _, _) in enumerate(OUTPUTS)}
_LOS_COLUMNS = column_index([_COLUMN[n] for n in LOS_OUTPUTS])
_LOS_SOURCES, _LOS_SCALE = (np.array(v) for v in zip(*LOS_OUTPUTS.values()))
_READ_COLUMNS = column_index([_COLUMN[n] for n in READ_OUTPUTS])
_READ_SOURCES = np.array([_I[p] for p, _ in READ_OUTPUTS.values()])
_READ_SCALE = np.array([k for _, k in READ_OUTPUTS.values()])
POSE_SIGNALS = tuple((f"{body}_{axis}", unit, f"{body}'s {what} (3-D viewing; local frame at the pursuer's start)")
                     for body in ("pursuer", "target")
                     for axis, unit, what in (("north_ft", "ft", "north position"), ("east_ft", "ft", "east position"),
                                              ("down_ft", "ft", "down position"), ("roll_deg", "deg", "roll angle"),
                                              ("pitch_deg", "deg", "pitch angle"), ("yaw_deg", "deg", "heading")))


def _unit(commands: np.ndarray) -> np.ndarray:
    """Commands clipped to JSBSim's normalised range [-1, 1]."""
    return np.minimum(np.maximum(commands, -1.0), 1.0)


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
        self._trim_commands = np.array([self.trim.commands.get(c.property, 0.0) for c in spec.controls])
        self._runs: list = []     # every replica's fdm.run, and the property nodes' setters and getters
        self._setters: list = []
        self._getters: list = []
        self._y = np.zeros((0, len(self.output_signals)))
        lim, a = spec.limits, spec.limits.max_alpha_deg / DEG
        # every READ column must be finite; these must also lie within their limits
        self._lower = np.full(len(READ), -np.inf)
        self._upper = np.full(len(READ), np.inf)
        for name, lo, hi in (("h-agl-ft", lim.floor_ft, np.inf), ("vc-kts", -np.inf, lim.max_calibrated_airspeed_kt),
                             ("mach", -np.inf, lim.max_mach), ("alpha-rad", -a, a)):
            self._lower[_I[name]], self._upper[_I[name]] = lo, hi
        self._model: VehicleModel | None = None
        self.target.reset()
        mu0, lambda0 = self._line_of_sight(trimmed[None])[0, :2]
        self.reticle_rad = (float(mu0), float(lambda0))  # where the target sits at trim (rad)
        self._reticle = np.array([mu0, lambda0, 0.0, 0.0, 0.0])  # in line_of_sight's columns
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
        self._y_observed = self._y.take(self._observed, axis=1)

    def reset(self, rng: np.random.Generator, n_replicas: int) -> None:
        """Fresh FDMs at the trimmed state (JSBSim keeps engine state across run_ic, so a reused FDM would not
        repeat its run), and the property nodes every tick writes and reads, replica after replica."""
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
        self._read = self._get_properties()
        self._throttle = self._speed_law(self._read)
        self._set_outputs(self._read)

    def close(self) -> None:
        """The replicas' FDMs are released."""
        self._runs, self._setters, self._getters = [], [], []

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
        self._set_commands(self.stick_commands(u), self._throttle)
        self._run_fdms()
        self._read = self._get_properties()
        self.target.advance(self.dt)
        self._t_s += self.dt
        self._check(self._read)
        self._throttle = self._speed_law(self._read)
        self._set_outputs(self._read)

    def _set_commands(self, commands: np.ndarray, throttle: np.ndarray) -> None:
        """Every replica's commands (n, m) and throttle (n,), the same to every engine, written to JSBSim."""
        n, m = commands.shape
        values = np.empty((n, m + len(self._engines)))
        values[:, :m], values[:, m:] = commands, throttle[:, None]
        for set_value, value in zip(self._setters, values.ravel().tolist()):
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

    def _speed_law(self, r: np.ndarray) -> np.ndarray:
        """The throttle held over the next tick, from the replicas' airspeed now."""
        return self.throttle_for(r[:, _I["vt-fps"]])

    def stick_commands(self, stick: np.ndarray) -> np.ndarray:
        """The JSBSim commands of pilot inputs (n, m): trim + gain x input, clipped to [-1, 1]."""
        return _unit(self._trim_commands + self._gains * stick)

    def throttle_for(self, airspeed_ft_s: np.ndarray) -> np.ndarray:
        """The speed law: trim - K_V (V - V_trim), clipped to [0, 1]."""
        return np.minimum(np.maximum(
            self._throttle0 - self.spec.speed_gain_per_ft_s * (airspeed_ft_s - self.trim.true_airspeed_ft_s), 0.0), 1.0)

    def _check(self, r: np.ndarray) -> None:
        """One SimulationError for the first replica that is not finite, low, fast or stalled."""
        within = (r >= self._lower) & (r <= self._upper)  # False for a NaN too
        if within.all():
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

    def _line_of_sight(self, r: np.ndarray) -> np.ndarray:
        """(mu, lambda, D, mu', lambda') per replica, rad, ft, rad/s; (n, 5). The target's position relative to the
        pursuer and its velocity, ECEF, are rotated together into the body axes, [d, V_T] = C_be [p_T - p, V_T],
        and d' = V_T - V - omega x d (`geometry.line_of_sight`)."""
        position, velocity = self.target.ecef()
        relative = np.empty((r.shape[0], 3, 2))
        relative[:, :, 0], relative[:, :, 1] = position - r[:, 0:3], velocity
        body = earth.body_from_ecef(r[:, 3:8]) @ relative
        return line_of_sight(body[:, :, 0], body[:, :, 1] - r[:, 8:11], r[:, 11:14])

    def _set_outputs(self, r: np.ndarray) -> None:
        """The outputs at the replicas' READ columns `r`: every one (the commands' columns are filled by `outputs`)
        and the observed ones."""
        n = r.shape[0]
        y = np.zeros((n, len(self.output_signals)))
        y[:, _LOS_COLUMNS] = (self._line_of_sight(r) - self._reticle).take(_LOS_SOURCES, axis=1) * _LOS_SCALE
        y[:, _READ_COLUMNS] = r.take(_READ_SOURCES, axis=1) * _READ_SCALE
        y[:, _COLUMN["throttle_norm"]] = self._throttle
        if self._poses_observed:
            k = len(OUTPUTS) + len(self._gains)
            origin, c_ref = self._reference
            y[:, k:k + 3] = (r[:, 0:3] - origin) @ c_ref.T
            y[:, k + 3:k + 6] = r[:, 5:8] * DEG
            position, _ = self.target.ecef()
            y[:, k + 6:k + 9] = c_ref @ (position - origin)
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
