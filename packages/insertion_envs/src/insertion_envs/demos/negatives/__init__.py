"""Scripted negative demonstrators: failure strategies that never insert.

The paper gives as many *negative* demonstrations as positive ones, "in which we do not solve
the task and instead probe different possible failure modes"; the critic's demonstration
classifier learns from the contrast. Each strategy is one such failure mode, made plausible
(it touches the socket, it is near the hole, it pushes) so that the contrast teaches
something. The peg's are in :mod:`.peg`, the clip's in :mod:`.clip`; :mod:`.base` holds what
they share, including the guard that makes "never succeeds" hold by construction.
"""

from __future__ import annotations

import numpy as np

from insertion_envs.base_env import InsertionEnv
from insertion_envs.demos.negatives.base import (
    CLIP_GUARD_DEPTH,
    GUARD_DEPTH,
    NegativeDemonstrator,
)
from insertion_envs.demos.negatives.clip import (
    ClipEdgeHover,
    ClipMissAndProbe,
    ClipSlideOnFace,
    ClipStopShort,
    ClipTiltAndJam,
    MisalignedProngs,
    OneProng,
    RolledJab,
    RolledJabLeft,
)
from insertion_envs.demos.negatives.peg import (
    Hover,
    MissAndProbe,
    PastTheEdge,
    PegEdgeHover,
    PegSlideOnFace,
    PullAway,
    StopShort,
    TiltAndJam,
)

__all__ = [
    "CLIP_GUARD_DEPTH",
    "GUARD_DEPTH",
    "NEGATIVE_STRATEGIES",
    "NegativeDemonstrator",
    "make_negative",
    "strategies_for",
]


#: Failure strategies per task (env id prefix), by name. Collection takes them in turn, in this
#: order: of 25 clip negatives the first 3 strategies get 3 episodes, the other 8 get 2; of 25
#: peg negatives the first gets 4, the others 3. The ones that guard the wrist camera's blind
#: spots (``slide_on_face``, ``edge_hover``, the clip's ``rolled_jab_*``) come early.
NEGATIVE_STRATEGIES: dict[str, dict[str, type[NegativeDemonstrator]]] = {
    "PegInsert": {
        cls.name: cls
        for cls in (
            MissAndProbe,
            PegSlideOnFace,
            PegEdgeHover,
            StopShort,
            TiltAndJam,
            Hover,
            PastTheEdge,
            PullAway,
        )
    },
    "ClipInsert": {
        cls.name: cls
        for cls in (
            ClipMissAndProbe,
            ClipStopShort,
            ClipSlideOnFace,
            ClipEdgeHover,
            RolledJab,
            RolledJabLeft,
            ClipTiltAndJam,
            OneProng,
            MisalignedProngs,
            Hover,
            PullAway,
        )
    },
}


def strategies_for(env_id: str) -> dict[str, type[NegativeDemonstrator]]:
    """The failure strategies of the task of ``env_id`` (e.g. ``PegInsertRandom-v0``)."""
    for task, strategies in NEGATIVE_STRATEGIES.items():
        if env_id.split(":")[-1].startswith(task):
            return strategies
    raise KeyError(
        f"no negative demonstrators for {env_id}; known tasks: {list(NEGATIVE_STRATEGIES)}"
    )


def make_negative(
    env_id: str, strategy: str, env: InsertionEnv, rng: np.random.Generator | None = None
) -> NegativeDemonstrator:
    """A failure-strategy demonstrator for ``env`` (unwrapped) by name."""
    strategies = strategies_for(env_id)
    if strategy not in strategies:
        raise KeyError(
            f"unknown strategy {strategy!r} for {env_id}; choose from {list(strategies)}"
        )
    return strategies[strategy](env, rng)
