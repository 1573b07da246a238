"""Vehicles: what is flown. A task names a vehicle file; its kind decides the block."""

from __future__ import annotations

from pathlib import Path

from .linear import LinearVehicle, load_linear_vehicle


def load_vehicle(path: str | Path, dt: float) -> LinearVehicle:
    """The vehicle block of a vehicle file (a linear model file: ``[model]`` with its states and rows)."""
    return load_linear_vehicle(path, dt)


__all__ = ["LinearVehicle", "load_vehicle"]
