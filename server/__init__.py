"""KDMR Tuner's HTTP layer: settings, the shared service, routes and the ``kdmr`` CLI."""
