"""Design studies on Dask distributed: the cluster, the runner, optuna, the service."""
