"""The Dask cluster studies run on: an embedded LocalCluster, or an existing scheduler.

Without ``--scheduler`` the server starts a ``distributed.LocalCluster`` of worker processes,
one single-threaded worker per core (``--workers N``), the first time a study needs it (so
start-up to ``/healthz`` stays fast); with ``--scheduler tcp://HOST:8786``
(``KDMR_SCHEDULER``) it connects a ``distributed.Client`` to that scheduler instead. Either
way studies submit the same tasks (:func:`kdmr_core.study.members.evaluate_packed`), so a
worker needs only ``kdmr_core`` and its dependencies installed.

An unreachable scheduler is :class:`ClusterUnavailableError` within ``connect_timeout_s``
(the API answers 503 with the reason), never a hang.
"""

from __future__ import annotations

import threading
from typing import Any

from server.admission import cores
from server.heap import freeze_heap

#: The embedded cluster's workers: no statistical profiler (it samples every thread's stack
#: 100 times a second for a dashboard this cluster does not serve), and glibc's own malloc
#: thresholds instead of the Nanny's MALLOC_TRIM_THRESHOLD_=64 kB, which also fixes the mmap
#: threshold at 128 kB: every run's larger arrays were then fresh mappings, page faults on
#: every member (README); a worker's memory is one run's working set either way. Its event
#: loop's periodic work (the blocked-loop tick every 20 ms, the system monitor every 0.5 s,
#: the memory monitor every 0.1 s) runs less often: it cost ~3 % of a busy worker's CPU (a
#: member 3.80-3.83 -> 3.70 ms in a worker, 3.49 ms in a plain process), and this cluster
#: has no dashboard to feed; the memory limit is still checked every second.
LOCAL_WORKER_CONFIG = {"distributed.worker.profile.enabled": False,
                       "distributed.admin.tick.interval": "500ms",
                       "distributed.admin.system-monitor.interval": "5s",
                       "distributed.worker.memory.monitor-interval": "1s",
                       "distributed.nanny.pre-spawn-environ": {
                           "OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1,
                           "OPENBLAS_NUM_THREADS": 1}}


class ClusterUnavailableError(RuntimeError):
    """The Dask cluster cannot be reached or started (answered 503 with the reason)."""


class Cluster:
    """A lazily started Dask client (thread-safe).

    Args:
        scheduler: address of an existing scheduler (``tcp://host:8786``); None starts a
            LocalCluster.
        workers: LocalCluster workers (default one a core).
        connect_timeout_s: how long a connection to ``scheduler`` may take [s].
    """

    def __init__(self, scheduler: str | None = None, workers: int | None = None,
                 connect_timeout_s: float = 5.0) -> None:
        self.scheduler = scheduler
        self.workers = workers or cores()
        self.connect_timeout_s = connect_timeout_s
        self._lock = threading.Lock()
        self._client: Any = None
        self._local: Any = None
        self._warming: list[Any] = []
        self._closed = False

    def client(self) -> Any:
        """The ``distributed.Client``, connecting or starting the cluster on first use.

        Raises:
            ClusterUnavailableError: the scheduler is unreachable or the cluster cannot start.
        """
        with self._lock:
            if self._closed:
                raise ClusterUnavailableError("the server is shutting down")
            if self._client is None:
                self._client = self._connect()
                # Dask's objects (~35,000) live as long as the cluster: a full collection
                # would stall its scheduler and client in this process (server/heap.py)
                freeze_heap()
                # warm every worker in the background; kept so the tasks are not released
                self._warming = self._warm(self._client)
            return self._client

    def _connect(self) -> Any:
        import dask
        from distributed import Client, LocalCluster

        if self.scheduler is not None:
            try:
                return Client(self.scheduler, timeout=self.connect_timeout_s,
                              set_as_default=False)
            except (OSError, TimeoutError) as exc:
                raise ClusterUnavailableError(
                    f"the Dask scheduler {self.scheduler} cannot be reached within "
                    f"{self.connect_timeout_s:g} s ({type(exc).__name__}: {exc})") from exc
        try:
            with dask.config.set(LOCAL_WORKER_CONFIG):
                self._local = LocalCluster(n_workers=self.workers, threads_per_worker=1,
                                           processes=True, dashboard_address=None,
                                           silence_logs=40)
            return Client(self._local, set_as_default=False)
        except Exception as exc:  # start-up failures of any kind: say why, answer 503
            if self._local is not None:
                self._local.close()
                self._local = None
            raise ClusterUnavailableError(f"the local Dask cluster did not start: {exc}") \
                from exc

    def warm(self, timeout_s: float = 120.0) -> int:
        """Run :func:`kdmr_core.study.members.warm` on every connected worker and wait.

        Returns:
            the number of workers warmed.

        Raises:
            ClusterUnavailableError: the cluster cannot be reached.
            TimeoutError: a worker did not finish within ``timeout_s``.
        """
        client = self.client()
        futures = self._warm(client)
        for future in futures:
            future.result(timeout=timeout_s)
        return len(futures)

    def _warm(self, client: Any) -> list[Any]:
        """Warm-up tasks pinned one to each worker (a study's tasks queue behind them)."""
        from kdmr_core.study.members import warm

        try:
            workers = list(client.scheduler_info(n_workers=-1)["workers"])
        except Exception:  # no scheduler answer: nothing to warm
            return []
        return [client.submit(warm, workers=[w], allow_other_workers=False, pure=False)
                for w in workers]

    def worker_addresses(self) -> list[str]:
        """The connected workers' addresses, sorted (none before the cluster started)."""
        if self._client is None:
            return []
        try:
            return sorted(self._client.scheduler_info(n_workers=-1)["workers"])
        except Exception:  # a scheduler gone away: no workers
            return []

    def close(self) -> None:
        """Close the client and, if embedded, the LocalCluster and its worker processes."""
        with self._lock:
            self._closed = True
            client, local = self._client, self._local
            self._client = self._local = None
            self._warming = []
        if client is not None:
            client.close()
        if local is not None:
            local.close()
