"""JSBSim's bundled AH-1S (`ah1s`) at seed 001's condition, 40 ft and 15 kt: its rotor brought to speed, a trim,
and a linearisation. `simpilot compare hover` prints them beside the seed's own model, the one flown
(aircraft/huey_cobra_hover.toml says why).

Why JSBSim's own tools do not do it: after `run_ic` the rotor turns at 1 rpm and the rpm governor
(`fcs/rpm-governor-active-norm`) is off, so the model falls; FGTrim's controls are the throttle (overwritten
every frame by the governor), the cyclic and the pedals, but not the collective, so no trim can hold the
weight; and FGLinearization has no collective either (and leaves the rotor's rpm in the wrong unit). Here:

* spin-up: the governor on, the airframe frozen (`simulation/models/FGPropagate/enabled` = 0) for SPIN_UP_S,
  so the governor's slow integrator brings the rotor to its 324 rpm;
* trim: Newton's method on the four stick commands and the pitch and roll attitudes, zeroing the six body
  accelerations of level flight at the ground speed along north. Each evaluation starts the FDM at the state
  (`run_ic`), then freezes the airframe for SETTLE_S (JACOBIAN_SETTLE_S for the Jacobian's columns) so that
  the control lags, the rotor's inflow and the governor settle at that state, and reads the accelerations;
* linearisation: central differences of x' = f(x, u) at the trim, x = (u, v, w, p, q, r, phi, theta, psi, h),
  u the four commands: A with the rotor's and controls' internal states held (accelerations at `run_ic`), B
  quasi-steady (the airframe frozen LAG_SETTLE_S after a command step, the control lags settled).

The stick maps are made linear (`fcs/adj/collective-profile` 0, `fcs/adj/center-sensitivity` 1, as the model's
own flight-test script does), so the commands are proportional to the blade angles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import NumericalError
from .earth import body_from_ned
from .fdm import ACCELERATIONS, make_fdm

AIRCRAFT = "ah1s"
COMMANDS = ("fcs/collective-cmd-norm", "fcs/elevator-cmd-norm", "fcs/aileron-cmd-norm", "fcs/rudder-cmd-norm")
STATES = ("u_ft_s", "v_ft_s", "w_ft_s", "p_rad_s", "q_rad_s", "r_rad_s", "phi_rad", "theta_rad", "psi_rad", "h_ft")
KT_FT_S = 1.6878098571
DT_S = 1 / 120
SPIN_UP_S, SETTLE_S, JACOBIAN_SETTLE_S, LAG_SETTLE_S = 60.0, 120.0, 10.0, 1.0
#: residual weights: angular accelerations (rad/s^2) count ten times the linear ones (ft/s^2)
WEIGHTS = np.array([1.0, 1.0, 1.0, 10.0, 10.0, 10.0])
#: Newton's finite-difference steps (commands, then attitudes in rad) and the linearisation's (per state; commands)
TRIM_STEPS = np.array([2e-3, 2e-3, 2e-3, 2e-3, 1e-3, 1e-3])
STATE_STEPS = np.array([0.1, 0.1, 0.1, 2e-3, 2e-3, 2e-3, 2e-3, 2e-3, 2e-3, 0.5])
COMMAND_STEP = 0.01


@dataclass(frozen=True)
class HoverTrim:
    speed_kt: float
    h_agl_ft: float
    commands: np.ndarray  # COMMANDS
    theta_rad: float
    phi_rad: float
    residual: np.ndarray  # body accelerations at the trim (ft/s^2, rad/s^2)
    rotor_rpm: float
    iterations: int


def prepare(speed_kt: float, h_agl_ft: float):
    """The FDM at the condition with the rotor at speed (module docstring)."""
    fdm = make_fdm(AIRCRAFT, DT_S)
    fdm["ic/terrain-elevation-ft"] = 0.0
    fdm["ic/h-agl-ft"] = h_agl_ft
    fdm["ic/u-fps"] = speed_kt * KT_FT_S
    fdm.run_ic()
    fdm["fcs/adj/collective-profile"] = 0.0
    fdm["fcs/adj/center-sensitivity"] = 1.0
    fdm["fcs/collective-cmd-norm"] = 0.6
    fdm["fcs/rpm-governor-active-norm"] = 1.0
    _frozen(fdm, SPIN_UP_S)
    return fdm


def _frozen(fdm, seconds: float) -> None:
    """Run the FDM with the airframe held where it is (its internal states move)."""
    fdm["simulation/models/FGPropagate/enabled"] = 0
    for _ in range(int(round(seconds / fdm.get_delta_t()))):
        fdm.run()
    fdm["simulation/models/FGPropagate/enabled"] = 1


def _start(fdm, x: np.ndarray) -> None:
    u, v, w, p, q, r, phi, theta, psi, h = x
    for prop, value in (("ic/h-agl-ft", h), ("ic/phi-rad", phi), ("ic/theta-rad", theta), ("ic/psi-true-rad", psi),
                        ("ic/u-fps", u), ("ic/v-fps", v), ("ic/w-fps", w), ("ic/p-rad_sec", p), ("ic/q-rad_sec", q),
                        ("ic/r-rad_sec", r)):
        fdm[prop] = value
    fdm.run_ic()


def level_state(speed_kt: float, h_agl_ft: float, theta: float, phi: float) -> np.ndarray:
    """The state of level flight north at the ground speed with these attitudes (no wind)."""
    uvw = body_from_ned(phi, theta, 0.0) @ np.array([speed_kt * KT_FT_S, 0.0, 0.0])
    return np.array([*uvw, 0.0, 0.0, 0.0, phi, theta, 0.0, h_agl_ft])


def _accelerations(fdm, commands: np.ndarray, x: np.ndarray, settle_s: float) -> np.ndarray:
    for prop, value in zip(COMMANDS, commands):
        fdm[prop] = value
    _start(fdm, x)
    if settle_s:
        _frozen(fdm, settle_s)
    return np.array([fdm[a] for a in ACCELERATIONS])


def trim(fdm, speed_kt: float, h_agl_ft: float, tol: float = 2e-4, max_iter: int = 15) -> HoverTrim:
    """Newton's method on (commands, theta, phi) (module docstring); NumericalError when it does not converge."""
    z = np.array([0.55, -0.15, 0.19, 0.39, 0.0, -0.05])  # the model's own tabulated hover controls, roughly

    def residual(z, settle_s):
        return _accelerations(fdm, z[:4], level_state(speed_kt, h_agl_ft, z[4], z[5]), settle_s) * WEIGHTS

    for it in range(1, max_iter + 1):
        r = residual(z, SETTLE_S)
        if np.max(np.abs(r)) < tol:
            break
        J = np.column_stack([(residual(z + dz, JACOBIAN_SETTLE_S) - residual(z - dz, JACOBIAN_SETTLE_S)) / (2 * dz[j])
                             for j, dz in enumerate(np.diag(TRIM_STEPS))])
        step = np.linalg.solve(J, -r)
        z = z + step * min(1.0, 0.1 / np.max(np.abs(step)))
    else:
        raise NumericalError(f"the {AIRCRAFT} trim at {speed_kt:g} kt, {h_agl_ft:g} ft did not converge in {max_iter} "
                             f"iterations (largest weighted acceleration {np.max(np.abs(r)):.2e})")
    return HoverTrim(speed_kt, h_agl_ft, z[:4].copy(), float(z[4]), float(z[5]), r / WEIGHTS,
                     float(fdm["propulsion/engine/rotor-rpm"]), it)


def _derivatives(fdm, commands: np.ndarray, x: np.ndarray, settle_s: float) -> np.ndarray:
    """x' = f(x, u): the body accelerations and the Euler and height kinematics."""
    acc = _accelerations(fdm, commands, x, settle_s)
    u, v, w, p, q, r, phi, theta, psi, h = x
    turn = q * np.sin(phi) + r * np.cos(phi)
    down = body_from_ned(phi, theta, psi).T @ np.array([u, v, w])
    return np.concatenate([acc, [p + turn * np.tan(theta), q * np.cos(phi) - r * np.sin(phi), turn / np.cos(theta),
                                 -down[2]]])


def linearise(fdm, t: HoverTrim) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) at the trim by central differences (module docstring), x = STATES, u = COMMANDS."""
    x0 = level_state(t.speed_kt, t.h_agl_ft, t.theta_rad, t.phi_rad)
    A = np.column_stack([(_derivatives(fdm, t.commands, x0 + dx, 0.0) - _derivatives(fdm, t.commands, x0 - dx, 0.0))
                         / (2 * dx[j]) for j, dx in enumerate(np.diag(STATE_STEPS))])
    columns = []
    for du in np.diag(np.full(4, COMMAND_STEP)):
        plus = _derivatives(fdm, t.commands + du, x0, LAG_SETTLE_S)
        minus = _derivatives(fdm, t.commands - du, x0, LAG_SETTLE_S)
        columns.append((plus - minus) / (2 * COMMAND_STEP))
    _accelerations(fdm, t.commands, x0, SETTLE_S)  # the FDM left at the trim
    return A, np.column_stack(columns)
