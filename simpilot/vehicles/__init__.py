"""Vehicle models: linear aircraft files and their time-domain blocks."""

from .aircraft_file import Aircraft, load_aircraft, match_eigenvalues
from .linear import LinearVehicle

__all__ = ["Aircraft", "LinearVehicle", "load_aircraft", "match_eigenvalues"]
