"""User-facing errors: the CLI prints their message on one line and exits 2; an interrupted run exits
128 + its signal's number (130 Ctrl-C, 143 SIGTERM)."""

import signal


class SimpilotError(Exception):
    """Base class of every error simpilot reports to its user."""


class ConfigError(SimpilotError):
    """A data file (aircraft, task, filter) or a name in it is missing, malformed or inconsistent."""


class SimulationError(SimpilotError):
    """A run cannot proceed: diverging signals, a failed vehicle, bad run parameters."""


class NumericalError(SimpilotError):
    """A computation on a model fails: an unstable or non-converging model, an unsolvable Riccati
    equation, an ill-posed feedback loop, a plant no design rule can fly."""


class Interrupted(KeyboardInterrupt):
    """Work stopped by a signal (SIGINT: Ctrl-C, SIGTERM) at a tick boundary."""

    def __init__(self, signum: int = signal.SIGINT):
        super().__init__(int(signum))  # the number alone: it pickles
        self.signum = int(signum)
