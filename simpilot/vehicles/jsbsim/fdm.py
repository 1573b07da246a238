"""One JSBSim flight-dynamics model: made quiet, set to a rigid-body state, stepped and read.

JSBSim's own initial conditions (``ic/*``) and ``run_ic()`` set a state and evaluate the model's
accelerations at it without integrating; trim and linearisation evaluate the FDM that way, as JSBSim's
FGTrim and FGLinearization do.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from ...config import did_you_mean
from ...errors import ConfigError, SimulationError

try:
    import jsbsim
except ImportError:  # pragma: no cover - jsbsim is a dependency; this names the fix if it is missing
    jsbsim = None


class _Collect(jsbsim.FGLogger if jsbsim else object):
    """A JSBSim logger that keeps its messages (trim reports) instead of printing them."""

    def __init__(self):
        super().__init__()
        self.lines: list[str] = []
        self._parts: list[str] = []

    def set_level(self, level) -> None:
        self._parts = []

    def file_location(self, filename, line) -> None:
        pass

    def message(self, text) -> None:
        self._parts.append(str(text))

    def format(self, fmt) -> None:
        pass

    def flush(self) -> None:
        text = "".join(self._parts).strip()
        if text:
            self.lines.append(text)
        self._parts = []


LOG = _Collect() if jsbsim else None


#: JSBSim's integrators for the body rates and the attitude: Adams-Bashforth 3 (JSBSim's default, rectangular
#: Euler, lags the attitude half a step at 100 Hz: 5.8 % of a doublet's LOS response against the exact ZOH
#: of the linearisation, 1.5 % with these); the translational ones keep JSBSim's defaults (AB2, AB3)
ROTATIONAL_INTEGRATOR = 4


def _no_aircraft(aircraft: str, why: str = "") -> ConfigError:
    root = os.path.join(jsbsim.get_default_root_dir(), "aircraft")
    known = sorted(d for d in os.listdir(root) if os.path.isfile(os.path.join(root, d, f"{d}.xml")))
    return ConfigError(f"JSBSim has no aircraft {aircraft!r}{did_you_mean(aircraft, known)}"
                       f"{': ' + why if why else ''}; bundled: {', '.join(known)}")


def check_aircraft(aircraft: str) -> None:
    """Refuse an aircraft name JSBSim does not bundle (one that is drawn, not flown, is never loaded)."""
    if jsbsim is None:
        raise ConfigError("the JSBSim vehicle needs the 'jsbsim' package: pip install jsbsim")
    if not os.path.isfile(os.path.join(jsbsim.get_default_root_dir(), "aircraft", aircraft, f"{aircraft}.xml")):
        raise _no_aircraft(aircraft)


def make_fdm(aircraft: str, dt_s: float):
    """A JSBSim FDM of a bundled aircraft, stepping dt_s, printing nothing, its fuel frozen (the mass stays the
    trimmed one, as the linearisation's and the study's steady state: the A-4 burns ~1 lb/s, which alone
    drifts the trimmed turn by 2 deg of LOS in a minute) and its rotational integrators `ROTATIONAL_INTEGRATOR`."""
    if jsbsim is None:
        raise ConfigError("the JSBSim vehicle needs the 'jsbsim' package: pip install jsbsim")
    jsbsim.set_logger(LOG)
    jsbsim.FGJSBBase().debug_lvl = 0
    fdm = jsbsim.FGFDMExec(None)
    fdm.set_debug_level(0)
    try:
        ok = fdm.load_model(aircraft)
    except Exception as exc:  # jsbsim raises BaseError subclasses with a message
        ok, why = False, str(exc)
    else:
        why = ""
    if not ok:
        raise _no_aircraft(aircraft, why)
    fdm.set_dt(dt_s)
    fdm["propulsion/fuel_freeze"] = 1
    fdm["simulation/integrator/rate/rotational"] = ROTATIONAL_INTEGRATOR
    fdm["simulation/integrator/position/rotational"] = ROTATIONAL_INTEGRATOR
    return fdm


def check_properties(fdm, properties: dict[str, str]) -> None:
    """One ConfigError for the first property (what -> name) the loaded aircraft does not have (JSBSim would make
    a new one, and a command written there would drive nothing)."""
    pm = fdm.get_property_manager()
    for what, name in properties.items():
        if pm.get_node(name, False) is None:
            raise ConfigError(f"{what}: JSBSim's {fdm.get_model_name()} has no property {name!r}")


@dataclass(frozen=True)
class FlightState:
    """A rigid-body state: body velocity (ft/s) and rates (rad/s) relative to the earth, 3-2-1 Euler angles
    to the local north-east-down frame (rad), geodetic position (rad, ft above sea level)."""

    u: float
    v: float
    w: float
    p: float
    q: float
    r: float
    phi: float
    theta: float
    psi: float
    altitude_ft: float
    latitude_rad: float
    longitude_rad: float


#: the ic/* property setting each FlightState field; attitude is set before the body velocities (JSBSim
#: keeps the local-frame velocity when an Euler angle is set) and rates last
IC_PROPERTIES = (
    ("altitude_ft", "ic/h-sl-ft"), ("latitude_rad", "ic/lat-geod-rad"), ("longitude_rad", "ic/long-gc-rad"),
    ("phi", "ic/phi-rad"), ("theta", "ic/theta-rad"), ("psi", "ic/psi-true-rad"),
    ("u", "ic/u-fps"), ("v", "ic/v-fps"), ("w", "ic/w-fps"),
    ("p", "ic/p-rad_sec"), ("q", "ic/q-rad_sec"), ("r", "ic/r-rad_sec"),
)
#: body-axis accelerations relative to the earth: ft/s^2, then rad/s^2
ACCELERATIONS = ("accelerations/udot-ft_sec2", "accelerations/vdot-ft_sec2", "accelerations/wdot-ft_sec2",
                 "accelerations/pdot-rad_sec2", "accelerations/qdot-rad_sec2", "accelerations/rdot-rad_sec2")


def throttles(fdm) -> tuple[str, ...]:
    """The throttle command of every engine."""
    return tuple(f"fcs/throttle-cmd-norm[{i}]" for i in range(fdm.get_propulsion().get_num_engines()))


def start_engines(fdm) -> None:
    fdm["propulsion/set-running"] = -1
    fdm["gear/gear-cmd-norm"] = 0.0
    fdm["gear/gear-pos-norm"] = 0.0


def set_state(fdm, state: FlightState, commands: dict[str, float]) -> None:
    """The FDM at `state` with `commands` (property -> value) applied, its outputs evaluated (run_ic)."""
    for field, prop in IC_PROPERTIES:
        fdm[prop] = getattr(state, field)
    for prop, value in commands.items():
        fdm[prop] = value
    if not fdm.run_ic():
        raise SimulationError("JSBSim could not start at the trimmed state")


def accelerations(fdm) -> np.ndarray:
    return np.array([fdm[p] for p in ACCELERATIONS])
