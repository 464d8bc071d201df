"""Which maze an episode of a ball-maze env plays: shared by every maze world.

A fixed ``layout`` (constructor or ``reset(options={"layout": ...})``), or a maze
generated from the env's ``np_random`` (``size``, ``kind``, ``unsolvable``).
"""

from __future__ import annotations

from robomaze.maze import KINDS, Maze, as_maze, generate

RESET_OPTIONS = frozenset({"layout", "kind", "unsolvable"})


def apply_reset_options(env, options: dict | None) -> None:
    """Validate ``reset`` options and store them on ``env`` (they hold for later episodes too).

    ``env`` carries ``kind``, ``unsolvable``, ``fixed_layout`` and ``shape``.
    """
    options = dict(options or {})
    unknown = set(options) - RESET_OPTIONS
    if unknown:
        raise ValueError(f"unknown reset option(s) {sorted(unknown)}: expected some of {sorted(RESET_OPTIONS)}")
    if "kind" in options:
        if options["kind"] not in KINDS:
            raise ValueError(f"unknown kind {options['kind']!r}: expected one of {KINDS}")
        env.kind = options["kind"]
    if "unsolvable" in options:
        env.unsolvable = bool(options["unsolvable"])
    if "layout" in options:
        maze = as_maze(options["layout"])
        if maze.shape != env.shape:
            raise ValueError(f"reset layout has shape {maze.shape}; this env's spaces are {env.shape} "
                             f"(make a new env for another size)")
        env.fixed_layout = maze


def episode_maze(env, *, action_set: str = "diagonal") -> Maze:
    """The fixed layout, or a new maze drawn from ``env.np_random``."""
    if env.fixed_layout is not None:
        return env.fixed_layout
    return generate(env.shape[0], kind=env.kind, seed=int(env.np_random.integers(2**31 - 1)),
                    min_moves=env.min_moves, unsolvable=env.unsolvable, action_set=action_set)
