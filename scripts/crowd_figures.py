"""Pictures and social-force checks for envs/pedestrians/README.md.

    python scripts/crowd_figures.py

Writes room.png and corridor.png (top views with trails after 60 / 25 greedy
decisions, agent-neutral physics: the door gap in green, goal areas shaded, a
status line with the time, agents out and contacts so far) and, with
``--social-force``, social_force.md: RiMEA test 1 and the exit flow through the
0.8 m door of the HFV baseline for a few radius / desired-speed settings, with
the measured range of REFERENCES.md (1.0-1.8 persons/s).
"""

from __future__ import annotations

import os
import warnings

import cv2
import numpy as np

from robomaze.crowd import CrowdWorld, greedy_from_obs, rimea_test1, room
from robomaze.crowd.metrics import exit_flow
from robomaze.crowd.social_force import HFVParams, SocialForce
from robomaze.envs.pedestrians_v0 import parallel_env

warnings.filterwarnings("ignore", message="ignoring unknown reset option")
OUT = os.path.join(os.path.dirname(__file__), "..", "envs", "pedestrians")


def pictures():
    # the corridor's greedy crowd has crossed by decision ~55: picture it mid-way
    for scen, n, steps in (("room", 90, 60), ("corridor", 8, 25)):
        env = parallel_env(scen, n, render_mode="rgb_array", trail=30)
        env.reset(seed=0)
        obs = env._last_obs
        for _ in range(steps):
            obs, *_ = env.step_array(greedy_from_obs(obs))
        frame = env.render()
        cv2.imwrite(os.path.join(OUT, f"{scen}.png"), frame[..., ::-1])


def social_force_table(duration: float = 90.0, seeds=(0,)):
    lines = ["| setting | RiMEA 1 arrival (s) | 0.8 m door: arrived in 90 s (of 90) | exit flow (p/s) |",
             "|---|---|---|---|"]
    rimea = SocialForce(rimea_test1(), np.array([[0.3, 1.0]]), params=HFVParams(v0=1.33))
    rimea.run(60.0)
    for radius, v0 in ((0.25, 1.34), (0.25, 1.8), (0.3, 1.34), (0.3, 1.8)):
        flows, arrived = [], []
        for seed in seeds:
            w = CrowdWorld(room(), 90)
            w.reset(np.random.default_rng(seed))
            sf = SocialForce(room(), w.pos, params=HFVParams(v0=v0), radius=radius)
            sf.run(duration)
            flows.append(exit_flow(sf.arrival_time))
            arrived.append(int(np.isfinite(sf.arrival_time).sum()))
        lines.append(f"| r = {radius} m, v0 = {v0} m/s | {rimea.arrival_time[0]:.2f} (v0 = 1.33) | "
                     f"{np.mean(arrived):.1f} | {np.mean(flows):.2f} |")
    text = ("Social force baseline (HFV 2000, dt = 0.01 s), mean of seeds "
            f"{list(seeds)}; measured range at 0.8 m: 1.0-1.8 p/s.\n\n" + "\n".join(lines) + "\n")
    with open(os.path.join(OUT, "social_force.md"), "w") as f:
        f.write(text)
    print(text)


if __name__ == "__main__":
    import sys

    os.makedirs(OUT, exist_ok=True)
    pictures()
    if "--social-force" in sys.argv:
        social_force_table()
