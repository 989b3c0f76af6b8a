"""KDMR Tuner's numerical core: plant models, LQR, simulation, metrics. No I/O, no web."""
