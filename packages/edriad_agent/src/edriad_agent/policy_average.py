"""The deployed policy as a running average of the actor's weights (not in the paper).

With many learning updates per env step the actor's weights wander: in the main job on
PegInsertRandom-v0 one run's final actor inserted 0.40 greedy where its actor of 490 env steps
before inserted 0.70, and the same run deploying this average (over 250 steps) 0.92 (50
episodes each; docs/RESULTS.md, "The main job"). An exponential moving average over env
steps, the way SWA and Polyak-averaged evaluation policies smooth such wandering, deploys the
region the actor has been moving in rather than wherever the last update left it. The agent
still explores and learns with its online actor; only the greedy policy (evaluation,
``policies/``, ``load_policy``) changes.
"""

from __future__ import annotations

import copy

import torch

from edriad_agent.networks import Actor

#: Key of the average in a learner's state (a checkpoint's ``learner``), beside ``actor``.
AVERAGED_ACTOR = "averaged_actor"


def deployed_actor_state(learner_state: dict) -> dict:
    """The greedy policy's actor weights in a learner's saved state: the average if the run
    kept one, else the actor."""
    return learner_state.get(AVERAGED_ACTOR, learner_state["actor"])


class PolicyAverage:
    """Exponential moving average of an actor's weights over env steps: after an episode of
    ``n`` steps, ``average += (1 - (1 - 1/horizon)^n) (actor - average)``, as if it had been
    averaged after each of its steps with the actor the episode's learning left."""

    def __init__(self, actor: Actor, horizon_env_steps: int):
        if horizon_env_steps < 1:
            raise ValueError(f"horizon_env_steps must be >= 1, got {horizon_env_steps}")
        self.horizon = int(horizon_env_steps)
        self.actor = copy.deepcopy(actor).requires_grad_(False)

    @torch.no_grad()
    def restart(self, actor: Actor) -> None:
        """Forget the past: the average becomes ``actor`` (the start of interaction)."""
        for mine, theirs in zip(self.actor.parameters(), actor.parameters(), strict=True):
            mine.copy_(theirs)

    @torch.no_grad()
    def update(self, actor: Actor, env_steps: int) -> None:
        """Average in ``actor`` after ``env_steps`` steps of experience."""
        if env_steps < 0:
            raise ValueError(f"env_steps must be >= 0, got {env_steps}")
        weight = 1.0 - (1.0 - 1.0 / self.horizon) ** env_steps
        for mine, theirs in zip(self.actor.parameters(), actor.parameters(), strict=True):
            mine.lerp_(theirs, weight)

    def state_dict(self) -> dict:
        return self.actor.state_dict()

    def load_state_dict(self, state: dict) -> None:
        self.actor.load_state_dict(state)
