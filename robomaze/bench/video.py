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


def record_agent_video(env_id: str, agent: str, seed: int, out: str, *, budget: int | None = None,
                       hyperparameters: dict | None = None, max_steps: int = 2000, fps: int = 8) -> dict:
    """Film one episode of ``agent`` (planned or trained by its catalog policy hook) on ``env_id``."""
    import gymnasium as gym

    import robomaze  # noqa: F401
    from robomaze.agents.catalog import get_agent

    entry = get_agent(agent, env_id)
    if not entry.supports(env_id):
        raise ValueError(f"agent {agent!r} does not run on {env_id}")
    env = gym.make(env_id, render_mode="rgb_array")
    if "rgb_array" not in env.metadata.get("render_modes", []):
        raise ValueError(f"{env_id} has no rgb_array render mode, so it cannot be filmed")
    env.reset(seed=seed)
    policy_fn = entry.load_policy()(env, agent, seed=seed, budget=budget, **(hyperparameters or {}))
    # Real-time envs play at their own frame rate; slow macro envs (a tilt per
    # frame) hold each frame so that the video runs at ``fps``.
    env_fps = int(env.metadata.get("render_fps") or fps)
    rec = VideoRecorder(out, fps=env_fps, hold=1) if env_fps >= fps else \
        VideoRecorder(out, fps=fps, hold=-(-fps // env_fps))
    obs, info = env.reset(seed=seed)
    rec(env)
    # A shared-policy crowd env takes one agent's action per step and moves the
    # crowd once per round (info["cycle"]): film rounds, not visits, and count
    # ``max_steps`` in rounds there.
    cycle = info.get("cycle")
    steps, frames, ret, term, trunc = 0, 0, 0.0, False, False
    if policy_fn is not None:  # None: the agent refuses to act (e.g. unsolvable maze)
        while not (term or trunc) and frames < max_steps:
            obs, r, term, trunc, info = env.step(policy_fn(obs, info))
            ret += float(r)
            steps += 1
            if cycle is None or info.get("cycle") != cycle or term or trunc:
                cycle = info.get("cycle")
                frames += 1
                rec(env)
    env.close()
    rec.close()
    return {"video": out, "env": env_id, "agent": agent, "seed": seed, "steps": steps, "return": ret,
            "terminated": bool(term), "truncated": bool(trunc), "frames": len(rec.frames)}
