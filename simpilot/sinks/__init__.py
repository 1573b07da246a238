"""Sinks: what receives the signals of every tick (scores, logs, viewers)."""
