"""Vehicles: what is flown. A task names a vehicle file; the file's kind (its first table) picks the block."""

from __future__ import annotations

from difflib import get_close_matches
from pathlib import Path

from ..blocks import Vehicle
from ..config import read_toml
from ..errors import ConfigError
from .linear import LinearVehicle, load_linear_vehicle


def _load_jsbsim_vehicle(path: str | Path, dt: float) -> Vehicle:
    from .jsbsim import load_jsbsim_vehicle  # JSBSim is imported by the runs that fly it
    return load_jsbsim_vehicle(path, dt)


#: vehicle kinds: the table that marks a vehicle file of that kind -> the loader of its block
KINDS = {"model": load_linear_vehicle,    # a linear-model file (`linear.model_file`)
         "jsbsim": _load_jsbsim_vehicle}  # a JSBSim pursuit (`vehicles.jsbsim.reading`)


def load_vehicle(path: str | Path, dt: float) -> Vehicle:
    """The vehicle block of a vehicle file (its kind's loader refuses the keys that kind does not know)."""
    root, _ = read_toml(path)
    kinds = [k for k in KINDS if root.has(k)]
    if len(kinds) != 1:
        misspelt = [c for k in KINDS for c in get_close_matches(k, root.data, n=1) if c not in KINDS]
        hint = f" (is [{misspelt[0]}] a misspelling?)" if misspelt else ""
        raise ConfigError(f"{path}: a vehicle file has exactly one of the tables "
                          f"{', '.join(f'[{k}]' for k in KINDS)}{hint}")
    return KINDS[kinds[0]](path, dt)


__all__ = ["KINDS", "LinearVehicle", "load_vehicle"]
