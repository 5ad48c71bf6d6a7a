"""One EDRIAD learning update, and the Learner that owns networks, targets and optimisers.

One update on a batch, with S = environment steps so far (paper, Summary of losses):

    a' = pi_target(s'),  Z' = softmax(Q_target(s', a'))
    target = Phi(r + gamma (1 - terminated) Z')                     categorical_projection
    L_critic = L_TD + exp(-S/lambda_e) (L_c + L_p)
    L_actor  = ramp(S) L_AC + exp(-S/lambda_e) L_BC,   L_AC = -E[Q(s, pi(s))]

Both losses use the parameters from before the update (as in DDPG/D4PG); the critic's weights get
no gradient from L_AC and the actor none from L_critic. For speed the critic is evaluated once on
the stacked batch [(s, a); (s, pi(s))] (``Critic.forward_pair``), both losses are
backpropagated together in one backward pass, and fused Adam steps both networks. With the
distributional critic the update uses the hand-written backward of ``fused.py`` (same gradients,
no autograd bookkeeping; in float32 or with bfloat16 matrix products); ``fused_update=False``
keeps autograd (and, for bfloat16, CPU autocast) throughout. Targets are
copied from the online networks every ``target_update_period`` updates.

With ``clipped_double_q`` (not in the paper) a second critic and its target join: per transition
the target distribution is that of the target critic with the lower expected value, both critics
fit it (TD and head losses summed), and L_AC uses the first critic.
"""

from __future__ import annotations

import copy
from contextlib import nullcontext

import torch
import torch.nn.functional as F
from torch import Tensor

from edriad_agent import losses
from edriad_agent.config import EDRIADConfig
from edriad_agent.fused import fused_update_gradients
from edriad_agent.networks import Actor, Critic, CriticOutput
from edriad_agent.policy_average import AVERAGED_ACTOR, PolicyAverage
from edriad_agent.replay import Batch
from edriad_agent.runtime import tune_cpu_allocator, update_precision
from edriad_agent.schedule import ac_weight, demo_weight

#: Names of the values in the vector returned by :meth:`Learner.update` (metric names).
METRIC_NAMES = (
    "losses/critic_td",
    "losses/classification",
    "losses/progress",
    "losses/bc",
    "losses/actor_critic",
    "losses/critic_total",
    "losses/actor_total",
    "values/q_mean",
)


def _flatten(module: torch.nn.Module) -> tuple[torch.nn.Parameter, Tensor, list]:
    """Make ``module``'s parameters and their ``.grad`` views into two flat buffers."""
    params = list(module.parameters())
    total = sum(p.numel() for p in params)
    flat = torch.empty(total)
    grad = torch.zeros(total)
    offset = 0
    views = []
    for p in params:
        k = p.numel()
        flat[offset : offset + k].copy_(p.detach().reshape(-1))
        p.data = flat[offset : offset + k].view_as(p)
        p.grad = grad[offset : offset + k].view_as(p)
        views.append((p, p.grad))
        offset += k
    flat_param = torch.nn.Parameter(flat, requires_grad=params[0].requires_grad)
    flat_param.grad = grad
    return flat_param, grad, views


def _adam_step(opt: torch.optim.Adam) -> None:
    """``opt.step()`` for a fused Adam over one flat parameter, calling the fused kernel directly
    (the same kernel ``step`` runs, without its per-call Python bookkeeping). Falls back to
    ``opt.step()`` for the first step (which creates the state) or any other optimiser."""
    group = opt.param_groups[0]
    state = opt.state.get(group["params"][0]) if len(group["params"]) == 1 else None
    if not state or not group.get("fused") or group["amsgrad"] or group["maximize"]:
        opt.step()
        return
    p = group["params"][0]
    state["step"].add_(1)
    beta1, beta2 = group["betas"]
    try:
        torch._fused_adam_(
            [p], [p.grad], [state["exp_avg"]], [state["exp_avg_sq"]], [], [state["step"]],
            amsgrad=False, lr=group["lr"], beta1=beta1, beta2=beta2,
            weight_decay=group["weight_decay"], eps=group["eps"], maximize=False,
            grad_scale=None, found_inf=None,
        )  # fmt: skip
    except (AttributeError, TypeError, RuntimeError):  # pragma: no cover - other torch builds
        state["step"].sub_(1)
        opt.step()


def _adam(params, lr: float, config: EDRIADConfig) -> torch.optim.Adam:
    betas = (config.adam_beta1, config.adam_beta2)
    try:
        return torch.optim.Adam(params, lr=lr, betas=betas, fused=True)
    except (RuntimeError, TypeError):  # pragma: no cover - fused unavailable
        return torch.optim.Adam(params, lr=lr, betas=betas, foreach=True)


class Learner:
    """Networks, target networks, optimisers and the update step."""

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        config: EDRIADConfig,
        obs_offset: Tensor | None = None,
        obs_scale: Tensor | None = None,
    ):
        self.config = config
        self.obs_dim, self.act_dim = obs_dim, act_dim
        if config.tune_allocator:
            tune_cpu_allocator()
        self.actor = Actor(obs_dim, act_dim, config.actor_hidden)

        def new_critic() -> Critic:
            return Critic(
                obs_dim, act_dim, config.critic_hidden, config.num_atoms, config.distributional,
                config.critic_layer_norm,
            )  # fmt: skip

        self.critic = new_critic()
        self.target_actor = copy.deepcopy(self.actor).requires_grad_(False)
        self.target_critic = copy.deepcopy(self.critic).requires_grad_(False)
        self.policy_average = None
        if config.policy_average_env_steps > 0:
            self.policy_average = PolicyAverage(self.actor, config.policy_average_env_steps)
        # the second critic of clipped double Q: its own initial weights, target and optimiser
        self.critic2 = self.target_critic2 = self.critic2_opt = None
        if config.clipped_double_q:
            self.critic2 = new_critic()
            self.target_critic2 = copy.deepcopy(self.critic2).requires_grad_(False)
        # each network's parameters (and gradients) are views into one flat buffer, so the
        # optimiser and the target copies are one kernel each
        self._actor_flat, self._actor_grad, actor_views = _flatten(self.actor)
        self._critic_flat, self._critic_grad, critic_views = _flatten(self.critic)
        self._grad_views = actor_views + critic_views
        self._target_actor_flat, _, _ = _flatten(self.target_actor)
        self._target_critic_flat, _, _ = _flatten(self.target_critic)
        self.actor_opt = _adam([self._actor_flat], config.actor_lr, config)
        self.critic_opt = _adam([self._critic_flat], config.critic_lr, config)
        if self.critic2 is not None:
            self._critic2_flat, self._critic2_grad, critic2_views = _flatten(self.critic2)
            self._grad_views += critic2_views
            self._target_critic2_flat, _, _ = _flatten(self.target_critic2)
            self.critic2_opt = _adam([self._critic2_flat], config.critic_lr, config)
        self._fused = (
            config.fused_update
            and config.distributional
            and not config.bc_only
            and not config.clipped_double_q
        )
        self.atoms = torch.linspace(config.v_min, config.v_max, config.num_atoms)
        offset = torch.zeros(obs_dim) if obs_offset is None else torch.as_tensor(obs_offset)
        scale = torch.ones(obs_dim) if obs_scale is None else torch.as_tensor(obs_scale)
        self.obs_offset = offset.float().clone()
        self.obs_inv_scale = (1.0 / scale.float()).clone()
        self.num_updates = 0
        self.low_precision_targets = None
        self.precision = update_precision(config.precision)
        self._autocast = self.precision == "bfloat16"

    # -- helpers -------------------------------------------------------------------------------
    @property
    def deployed_actor(self) -> Actor:
        """The greedy policy's actor: the weight average when ``policy_average_env_steps`` is
        set, else the online actor."""
        return self.actor if self.policy_average is None else self.policy_average.actor

    def normalize(self, obs: Tensor) -> Tensor:
        x = (obs - self.obs_offset) * self.obs_inv_scale
        clip = self.config.obs_clip
        return x if clip is None else x.clamp_(-clip, clip)

    def weights(self, env_steps: int) -> tuple[float, float]:
        """(demo loss weight, actor-critic weight) at S = ``env_steps``, with the switches."""
        c = self.config
        if c.bc_only:
            return 1.0, 0.0
        return (
            demo_weight(env_steps, c.lambda_e, c.demo_weight_floor),
            ac_weight(env_steps, c.lambda_ac, c.ac_ramp),
        )

    def attach_grads(self) -> None:
        """Point every parameter's ``.grad`` at its slice of the flat gradient buffer (undoes a
        ``zero_grad(set_to_none=True)`` by a caller, which would detach them)."""
        for p, view in self._grad_views:
            if p.grad is not view:
                p.grad = view

    @torch.no_grad()
    def q_value(self, obs: Tensor, action: Tensor) -> Tensor:
        """The critic's expected return of (raw observation, agent-unit action) pairs, (B,)."""
        return self._expected(self.critic(self.normalize(obs.float()), action.float()).value)

    def update_targets(self) -> None:
        self.low_precision_targets = None  # fused.py's bfloat16 copy of the old targets
        with torch.no_grad():
            self._target_actor_flat.copy_(self._actor_flat)
            self._target_critic_flat.copy_(self._critic_flat)
            if self.critic2 is not None:
                self._target_critic2_flat.copy_(self._critic2_flat)

    def _autocast_ctx(self):
        if self._autocast:
            return torch.autocast("cpu", dtype=torch.bfloat16)
        return nullcontext()

    # -- the update ----------------------------------------------------------------------------
    def compute_losses(self, batch: Batch, env_steps: int) -> tuple[Tensor, Tensor]:
        """Forward both losses on ``batch`` at S = ``env_steps``.

        Returns ``(total, metrics)``: ``total = L_critic + L_actor`` (a scalar whose gradient is
        the critic's gradient on the critic's parameters and the actor's on the actor's), and a
        detached vector ordered as :data:`METRIC_NAMES`.
        """
        c = self.config
        w_demo, w_ac = self.weights(env_steps)
        n = batch.obs.shape[0]
        zero = batch.reward.new_zeros(())
        obs = self.normalize(batch.obs)
        with self._autocast_ctx():
            pi = self.actor(obs)
            if c.bc_only:
                bc = losses.bc_loss(pi, batch.action, batch.expert, batch.positive, c.lambda_bc)
                vec = torch.stack([zero, zero, zero, bc, zero, zero, bc, zero])
                return bc, vec.detach().float()

            with torch.no_grad():
                next_obs = self.normalize(batch.next_obs)
                next_action = self.target_actor(next_obs)
                next_value = self.target_critic(next_obs, next_action).value.float()
                if self.critic2 is not None:
                    other = self.target_critic2(next_obs, next_action).value.float()
                    next_value = self._lower(next_value, other)
                discounts = c.discount * (1.0 - batch.terminated)
                if c.distributional:
                    next_probs = F.softmax(next_value, dim=-1)
                    target = losses.categorical_projection(
                        next_probs, batch.reward, discounts, self.atoms
                    )
                else:
                    target = batch.reward + discounts * next_value[:, 0]

            use_ac = w_ac != 0.0
            if use_ac:
                out = self.critic.forward_pair(obs, batch.action, pi)
            else:  # ramp(S) = 0 (pretraining): L_AC has no gradient, skip its critic pass
                out = self.critic(obs, batch.action)
            td, cls, prog = self._critic_terms(out, batch, target)
            q_all = self._expected(out.value)
            bc = (
                losses.bc_loss(pi.float(), batch.action, batch.expert, batch.positive, c.lambda_bc)
                if c.use_bc
                else zero
            )
            ac = losses.actor_critic_loss(q_all[n:]) if use_ac else zero
            critic_loss = td + w_demo * (cls + prog)
            if self.critic2 is not None:
                critic_loss = critic_loss + self._second_critic_loss(batch, obs, target, w_demo)
            actor_loss = w_ac * ac + w_demo * bc
            total = critic_loss + actor_loss
        q_mean = q_all[:n].mean()
        vec = torch.stack([td, cls, prog, bc, ac, critic_loss, actor_loss, q_mean])
        return total, vec.detach().float()

    def _expected(self, value: Tensor) -> Tensor:
        """Q per row of a critic's value head: the distribution's mean, or the scalar."""
        value = value.float()
        if self.config.distributional:
            return losses.expected_q(value, self.atoms)
        return value[:, 0]

    def _lower(self, value: Tensor, other: Tensor) -> Tensor:
        """Per row, whichever of two target critic outputs has the lower expected value."""
        first = self._expected(value) <= self._expected(other)
        return torch.where(first[:, None], value, other)

    def _critic_terms(
        self, out: CriticOutput, batch: Batch, target: Tensor
    ) -> tuple[Tensor, Tensor, Tensor]:
        """(L_TD, L_c, L_p) of a critic's output whose first B rows are ``batch``'s (s, a); a
        switched-off head loss is 0."""
        c = self.config
        n = batch.obs.shape[0]
        zero = batch.reward.new_zeros(())
        value = out.value[:n].float()
        if c.distributional:
            td = losses.distributional_td_loss(value, target)
        else:
            td = losses.scalar_td_loss(value[:, 0], target)
        cls = (
            losses.classification_loss(
                out.class_logit[:n].float(), batch.positive, batch.expert, c.lambda_c
            )
            if c.use_classification
            else zero
        )
        prog = (
            losses.progress_loss(
                out.progress[:n].float(), batch.progress, batch.positive, c.lambda_p
            )
            if c.use_progress
            else zero
        )
        return td, cls, prog

    def _second_critic_loss(self, batch: Batch, obs: Tensor, target: Tensor, w_demo: float):
        """The second critic's TD loss on the shared target, plus its weighted head losses."""
        td, cls, prog = self._critic_terms(self.critic2(obs, batch.action), batch, target)
        return td + w_demo * (cls + prog)

    def compute_gradients(self, batch: Batch, env_steps: int) -> Tensor:
        """Write the update's gradients into the parameters' ``.grad`` (no optimiser step);
        returns the metric vector. This is the first half of :meth:`update`."""
        w_demo, w_ac = self.weights(env_steps)
        self.attach_grads()
        if self._fused and w_ac != 0.0:
            dtype = torch.bfloat16 if self._autocast else torch.float32
            return fused_update_gradients(self, batch, w_demo, w_ac, dtype)
        self._actor_grad.zero_()
        self._critic_grad.zero_()
        if self.critic2 is not None:
            self._critic2_grad.zero_()
        total, vec = self.compute_losses(batch, env_steps)
        total.backward()
        return vec

    def update(self, batch: Batch, env_steps: int) -> Tensor:
        """One learning update; returns the metric vector (see :data:`METRIC_NAMES`)."""
        c = self.config
        vec = self.compute_gradients(batch, env_steps)
        w_ac = self.weights(env_steps)[1]
        if c.bc_only or c.use_bc or w_ac != 0.0:
            _adam_step(self.actor_opt)
        if not c.bc_only:
            _adam_step(self.critic_opt)
            if self.critic2_opt is not None:
                _adam_step(self.critic2_opt)
        self.num_updates += 1
        if self.num_updates % c.target_update_period == 0:
            self.update_targets()
        return vec

    # -- state ---------------------------------------------------------------------------------
    def state_dict(self) -> dict:
        extra = {}
        if self.critic2 is not None:
            extra = {
                "critic2": self.critic2.state_dict(),
                "target_critic2": self.target_critic2.state_dict(),
                "critic2_opt": self.critic2_opt.state_dict(),
            }
        if self.policy_average is not None:
            extra[AVERAGED_ACTOR] = self.policy_average.state_dict()
        return {
            **extra,
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "target_actor": self.target_actor.state_dict(),
            "target_critic": self.target_critic.state_dict(),
            "actor_opt": self.actor_opt.state_dict(),
            "critic_opt": self.critic_opt.state_dict(),
            "obs_offset": self.obs_offset,
            "obs_inv_scale": self.obs_inv_scale,
            "num_updates": self.num_updates,
        }

    def load_state_dict(self, state: dict) -> None:
        self.low_precision_targets = None
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        self.target_actor.load_state_dict(state["target_actor"])
        self.target_critic.load_state_dict(state["target_critic"])
        self.actor_opt.load_state_dict(state["actor_opt"])
        self.critic_opt.load_state_dict(state["critic_opt"])
        if self.critic2 is not None:
            self.critic2.load_state_dict(state["critic2"])
            self.target_critic2.load_state_dict(state["target_critic2"])
            self.critic2_opt.load_state_dict(state["critic2_opt"])
        self.obs_offset = state["obs_offset"].clone()
        self.obs_inv_scale = state["obs_inv_scale"].clone()
        self.num_updates = int(state["num_updates"])
        if self.policy_average is not None:
            self.policy_average.load_state_dict(state[AVERAGED_ACTOR])
