"""A run's 3D playback as a self-contained page: viser's scene recording and its client.

The robot scene of the dashboard (:class:`web.scene.RobotScene`) is built on a throwaway
viser server that nobody connects to, posed frame by frame with the recording's clock
advanced in between (``StateSerializer.insert_sleep``), and serialized into viser's own
embeddable client page: one HTML document with the client and the recording inlined, which
plays from disk with no server and no network.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import viser

from kdmr_core import Plant
from web.scene import CAMERA_LOOK_AT_M, CAMERA_POSITION_M, Frames, RobotScene

#: Frames per second of the recorded playback (real time).
RECORDING_FPS = 30


def playback_html(series: Mapping[str, np.ndarray], plant: Plant,
                  fps: float = RECORDING_FPS) -> str:
    """Viser's standalone page playing the run's scene in real time, from t = 0."""
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        recording = server.get_scene_serializer()
        server.initial_camera.position = CAMERA_POSITION_M
        server.initial_camera.look_at = CAMERA_LOOK_AT_M
        scene = RobotScene(server)
        frames = Frames.from_series(series, plant)
        scene.set_run(frames)
        dt = float(frames.t_s[1] - frames.t_s[0])
        step = max(1, round(1.0 / (fps * dt)))
        for k in range(0, len(frames.t_s), step):
            scene.show(k)
            recording.insert_sleep(step * dt)
        return recording.as_html()
    finally:
        server.stop()
