"""Hess's structural model of the adaptive pilot (seed 003): mathematics (`model`), time-domain block
(`block`), single-axis design rule (`rule`), multi-axis prediction (`prediction`), the task's pilot
(`design`) and its TOML reading (`reading`)."""
