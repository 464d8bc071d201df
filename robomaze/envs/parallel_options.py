"""Reset options of the PettingZoo envs, checked one way for all of them."""

from __future__ import annotations

import warnings


def reset_options(options: dict | None, known: set[str] | frozenset[str]) -> dict:
    """``options`` as a dict; unknown keys warn (naming the known ones) and are left unused.

    PettingZoo's ``parallel_api_test`` resets with ``options={"options": 1}`` and
    requires success, so a ParallelEnv cannot raise here as the Gymnasium envs do.
    """
    options = dict(options or {})
    unknown = set(options) - set(known)
    if unknown:
        warnings.warn(f"ignoring unknown reset option(s) {sorted(unknown)}: this env knows {sorted(known)}",
                      stacklevel=3)
    return options
