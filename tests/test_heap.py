"""The server's long-lived objects frozen out of full collections (server/heap.py)."""

from __future__ import annotations

import json
import subprocess
import sys

#: In a fresh interpreter: the server's imports, frozen; then what a full collection still
#: walks, and whether freed and cyclic objects are still reclaimed; then a study cluster.
PROBE = """
import gc, json, weakref
if __name__ == "__main__":
    import server.main  # noqa: F401 - the server's imports
    from server.heap import freeze_heap
    class Box:
        pass
    dropped = Box()
    gone = weakref.ref(dropped)
    frozen = freeze_heap(collect=False)
    out = {"frozen": frozen, "walked": len(gc.get_objects())}
    del dropped  # a frozen object without references: reference counting frees it
    out["dropped_freed"] = gone() is None
    a, b = Box(), Box()
    a.other, b.other = b, a  # a cycle made after the freeze: the collector finds it
    cycle = weakref.ref(a)
    del a, b
    gc.collect()
    out["cycle_collected"] = cycle() is None
    from server.studies.cluster import Cluster
    before = gc.get_freeze_count()
    cluster = Cluster(None, 1)
    cluster.client()
    out["cluster_frozen"] = gc.get_freeze_count() - before
    out["cluster_walked"] = len(gc.get_objects())
    cluster.close()
    print(json.dumps(out))
"""


def test_a_full_collection_walks_only_what_came_after_the_freeze(tmp_path) -> None:
    probe = tmp_path / "probe.py"  # a file: the cluster's worker processes re-import main
    probe.write_text(PROBE)
    done = subprocess.run([sys.executable, str(probe)], capture_output=True, text=True,
                          timeout=180, check=True)
    out = json.loads(done.stdout.strip().splitlines()[-1])
    # the imports leave ~190,000 tracked objects (server/heap.py); almost none stay walked
    assert out["frozen"] > 100_000
    assert out["walked"] < 1_000
    assert out["dropped_freed"] and out["cycle_collected"]
    # starting Dask's client (and here its scheduler) freezes its objects too
    assert out["cluster_frozen"] > 10_000
    assert out["cluster_walked"] < 0.05 * out["cluster_frozen"]
