"""McRuer's crossover-model pilot (seed 002): mathematics (`model`), time-domain block (`block`),
TOML reading (`reading`)."""
