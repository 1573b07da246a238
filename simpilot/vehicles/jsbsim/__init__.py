"""The JSBSim vehicle: a nonlinear aircraft per replica pursuing a target in a steady turn (seed 000 Sec. 3)."""

from .reading import load_jsbsim_vehicle, load_pursuit_file
from .vehicle import JsbsimVehicle, PursuitSpec

__all__ = ["JsbsimVehicle", "PursuitSpec", "load_jsbsim_vehicle", "load_pursuit_file"]
