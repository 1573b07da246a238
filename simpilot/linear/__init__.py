"""Linear models: continuous state space and exact discretisation, discrete systems and loops, model files."""
