"""A Python client of the KDMR Tuner REST API, typed by the server's own response models.

    from kdmr_client import Client

    with Client("http://127.0.0.1:8000") as kdmr:
        run = kdmr.run(preset="paper-fig5-left", pitch={"R": [[1e-4, 0], [0, 100]]})
        print(run.metric("pitch.settling_time_s"), run.share_url)
        v = run.series["pitch.v_mps"]          # a numpy array, full rate
        gains = kdmr.lqr(axis="pitch", preset="fixed-zmp").K

Series travel as a NumPy archive (``format=npz``), so they arrive as float64 arrays without a
JSON round trip; every other field is the same pydantic model the server sends.
"""

from kdmr_client.client import ApiError, Client, Run

__all__ = ["ApiError", "Client", "Run"]
