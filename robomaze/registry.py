"""Every environment robomaze registers, in one table.

Registration is lazy (string entry points) and versioned. The test suite
parametrises over this table, so a new row is covered by `check_env`, a
same-seed determinism rollout and a pickle round trip without touching a test.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gymnasium as gym


@dataclass(frozen=True)
class EnvEntry:
    id: str
    entry_point: str
    max_episode_steps: int | None = None
    reward_threshold: float | None = None
    kwargs: dict = field(default_factory=dict)
    family: str = ""
    vector_entry_point: str | None = None  # a native gymnasium VectorEnv, for gym.make_vec


ENVS: tuple[EnvEntry, ...] = (
    EnvEntry("robomaze/TiltMaze-v0", "robomaze.envs.tilt_maze:TiltMazeEnv", family="maze"),
    EnvEntry("robomaze/BallMaze-v0", "robomaze.envs.ball_maze:BallMazeEnv", family="maze"),
    EnvEntry("robomaze/IcubMaze-v0", "robomaze.envs.icub_maze:IcubMazeEnv", family="maze"),
    EnvEntry("robomaze/SwingyMonkey-v0", "robomaze.envs.swingy_monkey:SwingyMonkeyEnv",
             max_episode_steps=100_000, family="swingy",
             vector_entry_point="robomaze.envs.swingy_monkey:SwingyMonkeyVectorEnv"),
    EnvEntry("robomaze/PedestrianRoom-v0", "robomaze.envs.pedestrian_gym:PedestrianGymEnv",
             kwargs={"scenario": "room"}, family="pedestrians"),
    EnvEntry("robomaze/PedestrianCorridor-v0", "robomaze.envs.pedestrian_gym:PedestrianGymEnv",
             kwargs={"scenario": "corridor"}, family="pedestrians"),
    EnvEntry("robomaze/GridNav-v0", "robomaze.envs.gridnav:GridNavEnv", family="gridnav"),
    EnvEntry("robomaze/Explore-v0", "robomaze.envs.explore:ExploreEnv", family="explore"),
    EnvEntry("robomaze/Labyrinth-v0", "robomaze.envs.labyrinth:LabyrinthEnv", family="maze"),
)

# PettingZoo environments: module path -> family. Each module exposes parallel_env().
PARALLEL_ENVS: dict[str, str] = {"robomaze.envs.pedestrians_v0": "pedestrians",
                                 "robomaze.envs.gridnav_v0": "gridnav"}


def register_all() -> None:
    for e in ENVS:
        if e.id in gym.registry:
            continue
        gym.register(id=e.id, entry_point=e.entry_point, max_episode_steps=e.max_episode_steps,
                     reward_threshold=e.reward_threshold, kwargs=dict(e.kwargs),
                     vector_entry_point=e.vector_entry_point)


def env_ids(family: str | None = None) -> list[str]:
    return [e.id for e in ENVS if family is None or e.family == family]
