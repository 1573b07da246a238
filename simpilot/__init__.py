"""simpilot: a fixed-rate pilot-in-the-loop flight simulator."""

__version__ = "0.1.0"
