"""Names for a flight model's modes, from where its eigenvectors live.

Each eigenvector is scaled so its entries are comparable (velocities over the airspeed V, positions over
V / |s|, rates over |s|, so all read as angles), and its energy split among state groups
(`GROUPS`: longitudinal, lateral-directional, augmentation, LOS/turn geometry). The largest group and
the eigenvalue's kind and speed give the classical name (short period, phugoid, dutch roll, roll
subsidence, spiral); a mode whose largest group holds less than `COUPLED` of its energy is marked
coupled (in a 70 deg bank the longitudinal and lateral motions mix). A heuristic, printed as such.
"""

from __future__ import annotations

import numpy as np

from .statespace import StateSpace

GROUPS = {
    "longitudinal": ("u", "w", "q", "theta", "down_turn"),
    "lateral": ("v", "p", "r", "phi", "psi_turn"),
    "augmentation": ("pit1", "roll", "yaw1"),
    "geometry": ("vt", "wt", "lambda", "mu", "north_turn", "east_turn"),
}
COUPLED = 0.6
NAMES = {  # (group, complex, fast) -> name
    ("longitudinal", True, True): "short period", ("longitudinal", True, False): "phugoid",
    ("longitudinal", False, True): "pitch subsidence", ("longitudinal", False, False): "speed / height",
    ("lateral", True, True): "dutch roll", ("lateral", True, False): "lateral oscillation",
    ("lateral", False, True): "roll subsidence", ("lateral", False, False): "spiral",
    ("augmentation", True, True): "SAS", ("augmentation", True, False): "SAS",
    ("augmentation", False, True): "SAS filter", ("augmentation", False, False): "SAS washout",
    ("geometry", True, True): "LOS geometry", ("geometry", True, False): "turn geometry (rotating frame)",
    ("geometry", False, True): "LOS geometry", ("geometry", False, False): "range / position",
}


def name_modes(model: StateSpace, airspeed_ft_s: float) -> list[tuple[complex, str]]:
    """(eigenvalue, name) for every mode of `model`, fastest first."""
    s, vectors = np.linalg.eig(model.A)
    units = [state.unit for state in model.states]
    out = []
    for k in np.argsort(-np.abs(s)):
        speed = max(abs(s[k]), 1e-3)
        scale = np.array([1 / airspeed_ft_s if u == "ft/s" else speed / airspeed_ft_s if u == "ft" else
                          1 / speed if u == "rad/s" else 1.0 for u in units])
        v = vectors[:, k] * scale
        energy = np.abs(v) ** 2
        share = {g: sum(energy[i] for i, st in enumerate(model.states) if st.name in names)
                 for g, names in GROUPS.items()}
        total = sum(share.values()) or 1.0
        group = max(share, key=share.get)
        if abs(s[k]) < 1e-6:
            name = "neutral (integrator)"
        else:
            name = NAMES[(group, abs(s[k].imag) > 1e-9, abs(s[k]) > 1.0)]
            if share[group] / total < COUPLED:
                name += " (coupled)"
        out.append((complex(s[k]), name))
    return out
