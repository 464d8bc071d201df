"""mp4 videos of env episodes, rendered off-screen (imageio + imageio-ffmpeg)."""

from __future__ import annotations

import os

import numpy as np


class VideoRecorder:
    """Call with an env after reset and after each step; ``close()`` writes the file.

    Macro actions are slow events: ``hold`` repeats each frame so a tilt stays on
    screen long enough to see. Envs whose render returns a list of frames (a
    physics macro step) have every frame written.
    """

    def __init__(self, path: str, *, fps: int = 8, hold: int = 4):
        if not str(path).endswith(".mp4"):
            raise ValueError(f"video path must end in .mp4, got {path!r}")
        self.path, self.fps, self.hold = str(path), int(fps), int(hold)
        self.frames: list[np.ndarray] = []

    def __call__(self, env) -> None:
        frame = env.render()
        if frame is None:
            raise RuntimeError("the env rendered nothing: make it with render_mode='rgb_array'")
        frames = frame if isinstance(frame, list) else [frame]
        for f in frames:
            f = np.asarray(f)
            if f.ndim != 3 or f.shape[2] != 3 or f.dtype != np.uint8:
                raise ValueError(f"render() must give HxWx3 uint8 frames, got {f.shape} {f.dtype}")
            self.frames.extend([f] * (self.hold if not isinstance(frame, list) else 1))

    def close(self) -> str:
        import imageio.v2 as imageio

        if not self.frames:
            raise RuntimeError("no frames were captured")
        os.makedirs(os.path.dirname(os.path.abspath(self.path)), exist_ok=True)
        h, w = self.frames[0].shape[:2]
        # H.264 wants even sizes; pad rather than rescale.
        ph, pw = h + (h % 2), w + (w % 2)
        with imageio.get_writer(self.path, fps=self.fps, codec="libx264", quality=7,
                                macro_block_size=1) as writer:
            for f in self.frames:
                if f.shape[:2] != (ph, pw):
                    f = np.pad(f, ((0, ph - f.shape[0]), (0, pw - f.shape[1]), (0, 0)))
                writer.append_data(f)
        return self.path
