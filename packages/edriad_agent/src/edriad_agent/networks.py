"""Actor and critic networks (paper, Appendix: Network architectures) and action scaling.

Actor: linear layers ``actor_hidden`` (600, 400) with ReLU, then a linear layer to the action
dimension and tanh; the agent works in normalised actions in [-1, 1] per dimension and
:class:`ActionScaler` maps them affinely to the env's Box.

Critic: input = concat(normalised observation, normalised action); linear layers
``critic_hidden`` (800, 600, 60) with ReLU; one output layer with ``num_atoms`` (60) logits whose
softmax is the distribution of Q over bins evenly spaced on [v_min, v_max] = [0, 1], plus two
extra outputs read from the same last hidden layer: the demonstration-classification logit C^c and
the episode-progress estimate C^p (linear). The three heads share one weight matrix so that the
last layer is a single matmul; each head's rows get gradient only from its own loss. With
``distributional=False`` (the plain-TD ablation) the value head is one scalar Q. With
``layer_norm`` (not in the paper) each hidden pre-activation is normalised over its units, without
a learned scale and shift, before the ReLU.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor, nn


class CriticOutput(NamedTuple):
    value: Tensor
    """(B, num_atoms) logits of the Q distribution, or (B, 1) scalar Q for plain TD."""
    class_logit: Tensor
    """(B,) demonstration-classification logit C^c(s, a) (positive vs negative demo)."""
    progress: Tensor
    """(B,) episode-progress estimate C^p(s, a)."""


class _SplitLinear(torch.autograd.Function):
    """``x @ W.T + b`` whose weight gradient uses only the first ``n`` rows of the batch.

    The learner evaluates the critic once on ``[(s, a); (s, pi(s))]``: the first half feeds the
    critic losses (gradient to the critic's weights), the second half feeds L_AC (gradient to
    ``pi(s)`` only, the critic's weights are held fixed as in DDPG). Both halves share each matmul.
    """

    @staticmethod
    @torch.amp.custom_fwd(device_type="cpu")
    def forward(ctx, x: Tensor, weight: Tensor, bias: Tensor, n: int) -> Tensor:  # type: ignore[override]
        ctx.save_for_backward(x, weight)
        ctx.n = n
        return torch.addmm(bias, x, weight.t())

    @staticmethod
    @torch.amp.custom_bwd(device_type="cpu")
    def backward(ctx, grad: Tensor):  # type: ignore[override]
        x, weight = ctx.saved_tensors
        n = ctx.n
        grad_x = grad.mm(weight) if ctx.needs_input_grad[0] else None
        g = grad[:n]
        grad_w = g.t().mm(x[:n])
        grad_b = g.sum(0)
        return grad_x, grad_w, grad_b, None


class _SharedObsInput(torch.autograd.Function):
    """The critic's first layer on ``[(s, a); (s, pi)]`` with the observation part computed once.

    Weight gradients come from the ``(s, a)`` half only; the input gradient goes to ``pi`` only
    (observations and replayed actions are data).
    """

    @staticmethod
    @torch.amp.custom_fwd(device_type="cpu")
    def forward(ctx, obs, action, pi, weight, bias):  # type: ignore[override]
        n, d = obs.shape
        w_obs, w_act = weight[:, :d], weight[:, d:]
        base = torch.addmm(bias, obs, w_obs.t())
        out = base.new_empty((2 * n, weight.shape[0]))
        torch.addmm(base, action.to(base.dtype), w_act.t().to(base.dtype), out=out[:n])
        torch.addmm(base, pi.to(base.dtype), w_act.t().to(base.dtype), out=out[n:])
        ctx.save_for_backward(torch.cat([obs, action], dim=1), weight)
        ctx.n, ctx.d = n, d
        return out

    @staticmethod
    @torch.amp.custom_bwd(device_type="cpu")
    def backward(ctx, grad):  # type: ignore[override]
        x, weight = ctx.saved_tensors
        n, d = ctx.n, ctx.d
        g = grad[:n]
        grad_w = g.t().mm(x)
        grad_b = g.sum(0)
        grad_pi = grad[n:].mm(weight[:, d:]) if ctx.needs_input_grad[2] else None
        return None, None, grad_pi, grad_w, grad_b


def _mlp(sizes: list[int]) -> nn.ModuleList:
    return nn.ModuleList(nn.Linear(a, b) for a, b in zip(sizes[:-1], sizes[1:], strict=True))


class Actor(nn.Module):
    """pi(s): normalised observation -> normalised action in [-1, 1]^act_dim."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple[int, ...] = (600, 400)):
        super().__init__()
        self.obs_dim, self.act_dim = obs_dim, act_dim
        self.layers = _mlp([obs_dim, *hidden, act_dim])

    def forward(self, obs: Tensor) -> Tensor:
        h = obs
        for layer in self.layers[:-1]:
            h = F.relu(layer(h), inplace=True)
        return torch.tanh(self.layers[-1](h))


class Critic(nn.Module):
    """Q(s, a) as a distribution over ``num_atoms`` bins, plus the C^c and C^p heads."""

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        hidden: tuple[int, ...] = (800, 600, 60),
        num_atoms: int = 60,
        distributional: bool = True,
        layer_norm: bool = False,
    ):
        super().__init__()
        self.obs_dim, self.act_dim = obs_dim, act_dim
        self.value_dim = num_atoms if distributional else 1
        self.layer_norm = layer_norm
        self.layers = _mlp([obs_dim + act_dim, *hidden, self.value_dim + 2])

    def _activate(self, h: Tensor) -> Tensor:
        """A hidden layer's nonlinearity: [LayerNorm, then] ReLU. LayerNorm has no parameters
        here and works row by row, so the split passes of ``forward_pair`` stay valid."""
        if self.layer_norm:
            h = F.layer_norm(h, h.shape[-1:])
        return F.relu(h, inplace=True)

    def _split(self, out: Tensor) -> CriticOutput:
        v = self.value_dim
        return CriticOutput(out[:, :v], out[:, v], out[:, v + 1])

    def forward(self, obs: Tensor, action: Tensor) -> CriticOutput:
        h = torch.cat([obs, action], dim=-1)
        for layer in self.layers[:-1]:
            h = self._activate(layer(h))
        return self._split(self.layers[-1](h))

    @torch.no_grad()
    def hidden_activity(self, obs: Tensor, action: Tensor) -> list[Tensor]:
        """Per hidden layer, (rows, units) bool: which ReLU units fire on each row."""
        h = torch.cat([obs, action], dim=-1)
        firing = []
        for layer in self.layers[:-1]:
            h = self._activate(layer(h))
            firing.append(h > 0)
        return firing

    def active_units(self, obs: Tensor, action: Tensor) -> list[float]:
        """Per hidden layer, the mean share of its ReLU units that fire on a row: a critic whose
        units die (the dormant-neuron failure of value networks) tends to a constant Q."""
        return [float(f.float().mean()) for f in self.hidden_activity(obs, action)]

    def forward_pair(self, obs: Tensor, action: Tensor, pi: Tensor) -> CriticOutput:
        """Q on ``[(s, a); (s, pi(s))]`` (2B rows) in one pass per layer.

        The critic's weights get gradient from the first B rows only (the critic losses); the
        last B rows (L_AC) send gradient to ``pi`` only, the critic held fixed as in DDPG.
        """
        n = obs.shape[0]
        first = self.layers[0]
        h = self._activate(_SharedObsInput.apply(obs, action, pi, first.weight, first.bias))
        last = len(self.layers) - 1
        for i, layer in enumerate(self.layers[1:], start=1):
            h = _SplitLinear.apply(h, layer.weight, layer.bias, n)
            if i < last:
                h = self._activate(h)
        return self._split(h)


class ActionScaler:
    """Affine map between the agent's [-1, 1] actions and a bounded Box ``[low, high]``."""

    def __init__(self, low: np.ndarray, high: np.ndarray):
        low = np.asarray(low, dtype=np.float64)
        high = np.asarray(high, dtype=np.float64)
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
            raise ValueError("the action Box must have finite bounds to be scaled to [-1, 1]")
        if np.any(high <= low):
            raise ValueError("the action Box must have high > low in every dimension")
        self.low, self.high = low, high
        self._half = (high - low) / 2.0
        self._mid = (high + low) / 2.0

    def to_env(self, action: np.ndarray) -> np.ndarray:
        return self._mid + np.clip(action, -1.0, 1.0) * self._half

    def to_agent(self, action: np.ndarray) -> np.ndarray:
        return (np.asarray(action, dtype=np.float64) - self._mid) / self._half
