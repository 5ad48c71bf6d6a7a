"""The learning update with a hand-written backward pass (float32, distributional critic).

Same mathematics as :meth:`edriad_agent.learning.Learner.compute_losses` followed by autograd's
backward (tests and ``benchmarks/learner_speed.py`` check that the gradients agree to float
rounding); it only removes the autograd engine's bookkeeping and computes nothing that is not
needed: the critic's weight gradients from the (s, a) half of the stacked batch only, the input
gradient of the critic's first layer for the action columns of the (s, pi(s)) half only, no input
gradient into the observations. Gradients are written straight into the parameters' ``.grad``
buffers (``out=``). A critic with ``layer_norm`` (no learned scale and shift) is covered: below
each of its ReLUs the gradient passes LayerNorm's backward, row by row.

With ``dtype=torch.bfloat16`` the matrix products (forward and backward) run in bfloat16 on
bfloat16 copies of the weights, which CPUs with AMX multiply several times faster; what is
sensitive to rounding stays in float32: the softmaxes, the losses and their output gradients,
LayerNorm's row statistics, the gradients written to ``.grad`` (the optimiser's state and the
weights themselves are float32 throughout, as under autocast).

Gradients of the losses with respect to the critic's outputs (B = batch size):

- value logits, (s, a) half: ``(softmax - target) / B`` (KL / cross-entropy; target sums to 1)
- value logits, (s, pi) half: ``-w_ac / B * p * (z - Q)`` (from L_AC = -mean sum p z)
- classification logit: ``w_demo * lambda_c * expert * (sigmoid - positive) / B``
- progress: ``w_demo * lambda_p * 2 * positive * (C^p - chi) / B``
- and into the actor's output: ``w_demo * lambda_BC * 2 * expert * positive * (pi - a) / B``
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

from edriad_agent import losses
from edriad_agent.replay import Batch

_relu_backward_ = torch.ops.aten.threshold_backward.grad_input


def _through_relu(g: Tensor, weight: Tensor, h: Tensor) -> Tensor:
    """Gradient below a linear layer and the ReLU whose output was ``h``: ``(g @ W) * (h > 0)``,
    the mask applied in place (one pass over the activations, no second buffer)."""
    g = g.mm(weight)
    return _relu_backward_(g, h, 0.0, grad_input=g)


#: LayerNorm's epsilon, as ``torch.nn.functional.layer_norm``'s default (what ``Critic`` uses).
_LN_EPS = 1e-5


def _unit_affine(pre: Tensor) -> tuple[Tensor | None, Tensor | None]:
    """LayerNorm's (scale, shift) for ``pre``: none in float32; in a lower precision a float32
    identity, which makes ATen's kernel keep the row statistics in float32 (its mixed-dtype
    path; the normalised values themselves are rounded to ``pre``'s dtype)."""
    if pre.dtype == torch.float32:
        return None, None
    width = pre.shape[-1]
    return torch.ones(width), torch.zeros(width)


def _activate(pre: Tensor, layer_norm: bool, norms: list | None = None) -> Tensor:
    """[LayerNorm, then] ReLU, in place where it can be; ``norms`` collects what LayerNorm's
    backward needs per layer (its input, row means and 1 / std)."""
    if not layer_norm:
        return pre.clamp_min_(0.0)
    scale, shift = _unit_affine(pre)
    out, mean, rstd = torch.native_layer_norm(pre, pre.shape[-1:], scale, shift, _LN_EPS)
    if norms is not None:
        norms.append((pre, mean, rstd))
    return out.clamp_min_(0.0)


def _through_layer_norm(g: Tensor, pre: Tensor, mean: Tensor, rstd: Tensor) -> Tensor:
    """Gradient below a LayerNorm without learned affine from the gradient ``g`` above it
    (ATen's own kernel, the one autograd calls)."""
    scale, _ = _unit_affine(pre)
    return torch.ops.aten.native_layer_norm_backward(
        g, pre, pre.shape[-1:], mean, rstd, scale, None, [True, False, False]
    )[0]


class _Weights:
    """A linear layer's weight and bias in the compute dtype (the parameters themselves when
    that is theirs), and where its gradients go."""

    def __init__(self, layer, dtype: torch.dtype):
        self.weight, self.bias = layer.weight.to(dtype), layer.bias.to(dtype)
        self.weight_grad, self.bias_grad = layer.weight.grad, layer.bias.grad


def _target_weights(learner, dtype: torch.dtype) -> tuple[list[_Weights], list[_Weights]]:
    """The target networks' layers in ``dtype``. A lower-precision copy is kept on the learner
    until the targets change (``Learner.update_targets`` and ``load_state_dict`` drop it), so
    it is made once per ``target_update_period`` updates, not once per update."""
    cached = learner.low_precision_targets
    if dtype != torch.float32 and cached is not None and cached[0] == dtype:
        return cached[1], cached[2]
    actor = [_Weights(layer, dtype) for layer in learner.target_actor.layers]
    critic = [_Weights(layer, dtype) for layer in learner.target_critic.layers]
    if dtype != torch.float32:
        learner.low_precision_targets = (dtype, actor, critic)
    return actor, critic


def _write_grads(w: _Weights, g: Tensor, h: Tensor) -> None:
    """``w``'s gradients from the gradient ``g`` at its output and its input ``h``."""
    if g.dtype == w.weight_grad.dtype:
        torch.mm(g.t(), h, out=w.weight_grad)
    else:  # no mixed-dtype out= on CPU: the product in g's dtype, then widened
        w.weight_grad.copy_(g.t().mm(h))
    torch.sum(g, 0, dtype=w.bias_grad.dtype, out=w.bias_grad)


def _mlp_forward(
    layers: list[_Weights], x: Tensor, keep: list[Tensor] | None = None, layer_norm: bool = False
) -> Tensor:
    """ReLU MLP without the output nonlinearity; ``keep`` collects the hidden activations."""
    h = x
    for layer in layers[:-1]:
        h = _activate(torch.addmm(layer.bias, h, layer.weight.t()), layer_norm)
        if keep is not None:
            keep.append(h)
    last = layers[-1]
    return torch.addmm(last.bias, h, last.weight.t())


@torch.no_grad()
def fused_update_gradients(
    learner, batch: Batch, w_demo: float, w_ac: float, dtype: torch.dtype = torch.float32
) -> Tensor:
    """Write d(L_critic + L_actor)/d(params) into ``.grad``; return the metric vector.
    ``dtype``: that of the matrix products (float32, or bfloat16; see the module's docstring)."""
    c = learner.config
    critic = learner.critic
    alayers = [_Weights(layer, dtype) for layer in learner.actor.layers]
    layers = [_Weights(layer, dtype) for layer in critic.layers]
    atoms = learner.atoms
    num_atoms = atoms.shape[0]
    n, d = batch.obs.shape
    inv_n = 1.0 / n
    obs = learner.normalize(batch.obs).to(dtype)
    next_obs = learner.normalize(batch.next_obs).to(dtype)
    action = batch.action.to(dtype)

    # target distribution
    target_actor, target_critic = _target_weights(learner, dtype)
    next_action = torch.tanh(_mlp_forward(target_actor, next_obs))
    ln = critic.layer_norm
    next_out = _mlp_forward(target_critic, torch.cat([next_obs, next_action], 1), layer_norm=ln)
    next_probs = F.softmax(next_out[:, :num_atoms].float(), dim=-1)
    discounts = c.discount * (1.0 - batch.terminated)
    target = losses.categorical_projection(next_probs, batch.reward, discounts, atoms)

    # actor forward
    actor_acts: list[Tensor] = [obs]
    pi = torch.tanh(_mlp_forward(alayers, obs, actor_acts))

    # critic forward on [(s, a); (s, pi)], observation part of the first layer computed once
    first = layers[0]
    w_obs, w_act = first.weight[:, :d], first.weight[:, d:]
    base = torch.addmm(first.bias, obs, w_obs.t())
    z = base.new_empty((2 * n, first.weight.shape[0]))
    torch.addmm(base, action, w_act.t(), out=z[:n])
    torch.addmm(base, pi, w_act.t(), out=z[n:])
    norms: list[tuple[Tensor, Tensor, Tensor]] = []
    z = _activate(z, ln, norms)
    critic_acts = [z]
    for layer in layers[1:-1]:
        z = _activate(torch.addmm(layer.bias, z, layer.weight.t()), ln, norms)
        critic_acts.append(z)
    last = layers[-1]
    out = torch.addmm(last.bias, z, last.weight.t()).float()
    logits = out[:, :num_atoms]
    probs = F.softmax(logits, dim=-1)
    q = probs @ atoms

    # loss values (for the metrics) and gradients with respect to the outputs
    dout = torch.zeros_like(out)
    log_p = F.log_softmax(logits[:n], dim=-1)
    td = (torch.xlogy(target, target) - target * log_p).sum(-1).mean()
    dout[:n, :num_atoms] = (probs[:n] - target) * inv_n
    zero = td.new_zeros(())
    expert, positive = batch.expert, batch.positive
    cls = prog = bc = zero
    if c.use_classification:
        cl = out[:n, num_atoms]
        cls = losses.classification_loss(cl, positive, expert, c.lambda_c)
        dout[:n, num_atoms] = (
            (w_demo * c.lambda_c * inv_n) * expert * (torch.sigmoid(cl) - positive)
        )
    if c.use_progress:
        err = out[:n, num_atoms + 1] - batch.progress
        prog = c.lambda_p * (positive * err * err).mean()
        dout[:n, num_atoms + 1] = (2.0 * w_demo * c.lambda_p * inv_n) * positive * err
    q_pi = q[n:]
    ac = -q_pi.mean()
    dout[n:, :num_atoms] = (-w_ac * inv_n) * probs[n:] * (atoms - q_pi[:, None])

    # critic backward: weight gradients from the (s, a) half only
    g = dout.to(dtype)
    for i in range(len(layers) - 1, 0, -1):
        layer, h = layers[i], critic_acts[i - 1]
        _write_grads(layer, g[:n], h[:n])
        g = _through_relu(g, layer.weight, h)
        if ln:
            g = _through_layer_norm(g, *norms[i - 1])
    _write_grads(first, g[:n], torch.cat([obs, action], 1))
    dpi = g[n:].mm(w_act).float()

    # actor backward: L_AC through the critic, plus L_BC
    pi = pi.float()
    if c.use_bc:
        diff = pi - batch.action
        mask = expert * positive
        bc = c.lambda_bc * (mask * (diff * diff).sum(-1)).mean()
        dpi.addcmul_(diff, mask[:, None], value=2.0 * w_demo * c.lambda_bc * inv_n)
    g = (dpi * (1.0 - pi * pi)).to(dtype)
    for i in range(len(alayers) - 1, -1, -1):
        layer, h = alayers[i], actor_acts[i]
        _write_grads(layer, g, h)
        if i > 0:
            g = _through_relu(g, layer.weight, h)

    critic_loss = td + w_demo * (cls + prog)
    actor_loss = w_ac * ac + w_demo * bc
    return torch.stack([td, cls, prog, bc, ac, critic_loss, actor_loss, q[:n].mean()])
