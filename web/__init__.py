"""KDMR Tuner dashboard (viser); built on the shared service, never on server/."""
