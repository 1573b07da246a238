"""User-facing errors: the CLI prints their message on one line and exits 2."""


class SimpilotError(Exception):
    """Base class of every error simpilot reports to its user."""


class ConfigError(SimpilotError):
    """A data file (aircraft, task) is missing, malformed or inconsistent."""


class SimulationError(SimpilotError):
    """A run cannot proceed: non-finite signals, unstable loop, bad run parameters."""
