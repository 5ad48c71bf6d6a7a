"""The EDRIAD update written plainly: separate critic passes for L_critic and L_AC,
``autograd.grad`` per network, per-parameter Adam, no fusion and no precision modes.

It is the oracle the package's own update (``Learner``, ``fused.py``) is checked against, by the
tests and by ``benchmarks/learner_speed.py``; it covers the paper's agent (distributional critic,
all losses on), not the variants beyond the paper.
"""

from __future__ import annotations

import copy
import math

import torch
import torch.nn.functional as F

from edriad_agent.learning import Learner


class ReferenceLearner:
    """The plain update: one step of L_critic and L_actor, written without any fusion."""

    def __init__(self, learner: Learner):
        c = self.config = learner.config
        self.actor = copy.deepcopy(learner.actor)
        self.critic = copy.deepcopy(learner.critic)
        self.target_actor = copy.deepcopy(learner.target_actor)
        self.target_critic = copy.deepcopy(learner.target_critic)
        betas = (c.adam_beta1, c.adam_beta2)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), c.actor_lr, betas, foreach=False)
        self.critic_opt = torch.optim.Adam(
            self.critic.parameters(), c.critic_lr, betas, foreach=False
        )
        self.atoms = learner.atoms.clone()
        self.offset, self.inv_scale = learner.obs_offset.clone(), learner.obs_inv_scale.clone()
        self.num_updates = 0

    def gradients(self, b, env_steps: int):
        """(critic gradients, actor gradients, losses) of one update, without stepping."""
        c = self.config
        w_e = math.exp(-env_steps / c.lambda_e)
        w_ac = min((env_steps / c.lambda_ac) ** 2, 1.0)
        obs = (b.obs - self.offset) * self.inv_scale
        next_obs = (b.next_obs - self.offset) * self.inv_scale
        with torch.no_grad():
            p = F.softmax(self.target_critic(next_obs, self.target_actor(next_obs)).value, -1)
            tz = b.reward[:, None] + c.discount * (1 - b.terminated[:, None]) * self.atoms
            tz = tz.clamp(c.v_min, c.v_max)
            dz = (c.v_max - c.v_min) / (c.num_atoms - 1)
            hat = (1 - (tz[:, None, :] - self.atoms[None, :, None]).abs() / dz).clamp(min=0)
            target = (hat * p[:, None, :]).sum(-1)
        out = self.critic(obs, b.action)
        log_p = F.log_softmax(out.value, -1)
        td = (torch.xlogy(target, target) - target * log_p).sum(-1).mean()
        ce = F.binary_cross_entropy_with_logits(out.class_logit, b.positive, reduction="none")
        cls = c.lambda_c * (b.expert * ce).mean()
        prog = c.lambda_p * (b.positive * (out.progress - b.progress) ** 2).mean()
        critic_loss = td + w_e * (cls + prog)
        pi = self.actor(obs)
        q = F.softmax(self.critic(obs, pi).value, -1) @ self.atoms
        bc = c.lambda_bc * (b.expert * b.positive * ((pi - b.action) ** 2).sum(-1)).mean()
        actor_loss = w_ac * (-q.mean()) + w_e * bc
        critic_grads = torch.autograd.grad(critic_loss, list(self.critic.parameters()))
        actor_grads = torch.autograd.grad(actor_loss, list(self.actor.parameters()))
        return critic_grads, actor_grads, (critic_loss.detach(), actor_loss.detach())

    def update(self, b, env_steps: int) -> None:
        critic_grads, actor_grads, _ = self.gradients(b, env_steps)
        for prm, g in zip(self.critic.parameters(), critic_grads, strict=True):
            prm.grad = g
        for prm, g in zip(self.actor.parameters(), actor_grads, strict=True):
            prm.grad = g
        self.critic_opt.step()
        self.actor_opt.step()
        self.num_updates += 1
        if self.num_updates % self.config.target_update_period == 0:
            self.target_actor.load_state_dict(self.actor.state_dict())
            self.target_critic.load_state_dict(self.critic.state_dict())
