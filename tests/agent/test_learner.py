"""The learning update: gradients reach the right networks, and it equals a plain reference."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from edriad_agent import Learner, ReplayBuffer, fast
from edriad_agent.losses import bc_loss, classification_loss, progress_loss
from edriad_agent.networks import Critic
from edriad_agent.reference import ReferenceLearner

OBS, ACT = 5, 3


def make_replay(n: int = 512, seed: int = 0, expert: float | None = None) -> ReplayBuffer:
    rng = np.random.default_rng(seed)
    rb = ReplayBuffer(OBS, ACT, initial_capacity=8)  # small: exercises growth
    ex = rng.uniform(size=n) < 0.5 if expert is None else np.full(n, expert)
    pos = ex * (rng.uniform(size=n) < 0.7)
    rb.add_batch(
        rng.normal(size=(n, OBS)), rng.uniform(-1, 1, (n, ACT)), rng.uniform(size=n) < 0.2,
        rng.normal(size=(n, OBS)), rng.uniform(size=n) < 0.1, ex, pos, rng.uniform(size=n) * pos,
    )  # fmt: skip
    return rb


def make_learner(**changes) -> Learner:
    torch.manual_seed(0)
    cfg = fast().replace(**changes)
    return Learner(OBS, ACT, cfg, torch.randn(OBS) * 0.1, torch.rand(OBS) + 0.5)


def grads(module) -> list[torch.Tensor]:
    return [
        p.grad.clone() if p.grad is not None else torch.zeros_like(p) for p in module.parameters()
    ]


def test_actor_receives_bc_gradient_during_pretraining():
    learner = make_learner()
    batch = make_replay(expert=1.0).sample(64, np.random.default_rng(1))
    total, _ = learner.compute_losses(batch, env_steps=0)  # ramp(0) = 0: only L_BC on the actor
    total.backward()
    got = grads(learner.actor)
    assert any(g.abs().sum() > 0 for g in got)
    learner.actor.zero_grad()
    pi = learner.actor(learner.normalize(batch.obs))
    bc_loss(pi, batch.action, batch.expert, batch.positive, 5.0).backward()
    for g, ref in zip(got, grads(learner.actor), strict=True):
        torch.testing.assert_close(g, ref)


def test_bc_gradient_not_overwritten_once_actor_critic_is_on():
    """The actor's gradient is the sum of L_AC and L_BC gradients (neither overwrites the other)."""
    learner = make_learner()
    batch = make_replay(expert=1.0).sample(64, np.random.default_rng(1))
    s = 400
    w_demo, w_ac = learner.weights(s)
    assert 0 < w_ac < 1 and 0 < w_demo < 1
    learner.compute_losses(batch, s)[0].backward()
    got = grads(learner.actor)
    with_bc = make_learner(use_bc=False)
    with_bc.compute_losses(batch, s)[0].backward()
    ac_only = grads(with_bc.actor)
    learner.actor.zero_grad()
    pi = learner.actor(learner.normalize(batch.obs))
    (w_demo * bc_loss(pi, batch.action, batch.expert, batch.positive, 5.0)).backward()
    bc_only = grads(learner.actor)
    for g, a, b in zip(got, ac_only, bc_only, strict=True):
        torch.testing.assert_close(g, a + b, atol=1e-6, rtol=1e-4)
    assert all(b.abs().sum() > 0 for b in bc_only)


def test_demo_weight_floor_keeps_bc_on_the_actor_late_in_training():
    s = 20_000  # exp(-S/lambda_e) = exp(-20) with fast()'s lambda_e
    paper, floored = make_learner(), make_learner(demo_weight_floor=0.3)
    assert paper.weights(s)[0] < 1e-8 and floored.weights(s) == (0.3, 1.0)
    batch = make_replay(expert=1.0).sample(64, np.random.default_rng(1))
    floored.compute_losses(batch, s)[0].backward()
    without_bc = make_learner(demo_weight_floor=0.3, use_bc=False)
    without_bc.compute_losses(batch, s)[0].backward()
    difference = [g - h for g, h in zip(grads(floored.actor), grads(without_bc.actor), strict=True)]
    assert all(d.abs().sum() > 0 for d in difference)  # L_BC still reaches the actor
    with pytest.raises(ValueError, match="demo_weight_floor"):
        fast().replace(demo_weight_floor=1.5)


def test_critic_receives_head_losses_and_no_actor_critic_gradient():
    learner = make_learner()
    batch = make_replay().sample(64, np.random.default_rng(2))
    s = 1000
    learner.compute_losses(batch, s)[0].backward()
    last_w = learner.critic.layers[-1].weight.grad
    v = learner.critic.value_dim
    assert last_w[v].abs().sum() > 0  # classification head row
    assert last_w[v + 1].abs().sum() > 0  # progress head row
    # the head rows' gradient is exactly that of w_demo * (L_c + L_p)
    w_demo, _ = learner.weights(s)
    fresh = make_learner()
    out = fresh.critic(fresh.normalize(batch.obs), batch.action)
    heads = classification_loss(out.class_logit, batch.positive, batch.expert, 100.0)
    heads = w_demo * (heads + progress_loss(out.progress, batch.progress, batch.positive, 1000.0))
    heads.backward()
    ref = fresh.critic.layers[-1].weight.grad
    torch.testing.assert_close(last_w[v:], ref[v:], atol=1e-6, rtol=1e-4)
    # ablation switches really remove the head gradients
    off = make_learner(use_classification=False, use_progress=False)
    off.compute_losses(batch, s)[0].backward()
    assert off.critic.layers[-1].weight.grad[v:].abs().sum() == 0


@pytest.mark.parametrize("env_steps", [0, 300, 5000])
def test_update_matches_plain_reference(env_steps):
    learner = make_learner()
    naive = ReferenceLearner(learner)
    rb, rng = make_replay(), np.random.default_rng(3)
    for _ in range(12):  # crosses a target copy (period 10)
        batch = rb.sample(64, rng)
        learner.update(batch, env_steps)
        naive.update(batch, env_steps)
    pairs = [(learner.actor, naive.actor), (learner.critic, naive.critic),
             (learner.target_critic, naive.target_critic)]  # fmt: skip
    for mine, ref in pairs:
        for p, q in zip(mine.parameters(), ref.parameters(), strict=True):
            torch.testing.assert_close(p, q, atol=2e-5, rtol=1e-4)


def test_targets_copied_every_period():
    learner = make_learner(target_update_period=3)
    rb, rng = make_replay(), np.random.default_rng(4)
    w0 = learner.target_critic.layers[0].weight.clone()
    for _ in range(2):
        learner.update(rb.sample(64, rng), 100)
    torch.testing.assert_close(learner.target_critic.layers[0].weight, w0)
    learner.update(rb.sample(64, rng), 100)
    torch.testing.assert_close(
        learner.target_critic.layers[0].weight, learner.critic.layers[0].weight
    )
    torch.testing.assert_close(
        learner.target_actor.layers[0].weight, learner.actor.layers[0].weight
    )


def test_pretraining_on_demos_fits_demo_actions():
    learner = make_learner()
    rb, rng = make_replay(expert=1.0), np.random.default_rng(5)
    # demo actions a deterministic function of the observation, so they can be cloned
    n = len(rb)
    rb.field("action")[:] = np.tanh(rb.field("obs")[:, :ACT])
    rb.field("positive")[:] = 1.0
    assert len(rb) == n
    first = learner.update(rb.sample(64, rng), 0)[3].item()
    for _ in range(300):
        last = learner.update(rb.sample(64, rng), 0)[3].item()
    assert last < 0.7 * first


def test_pretraining_trains_the_actor_as_behaviour_cloning_does():
    """Before interaction (S = 0) the actor-critic term's ramp is 0 and L_BC's weight is 1, so
    the pretrained actor is the BC baseline's: a pretrained start's evaluation is BC's."""
    rb = make_replay(expert=1.0)
    edriad, bc = make_learner(), make_learner(bc_only=True)
    for learner in (edriad, bc):
        rng = np.random.default_rng(3)
        for _ in range(20):
            learner.update(rb.sample(64, rng), 0)
    assert any(
        (p != q).any()
        for p, q in zip(bc.actor.parameters(), make_learner().actor.parameters(), strict=True)
    )
    for p, q in zip(edriad.actor.parameters(), bc.actor.parameters(), strict=True):
        torch.testing.assert_close(p, q)


def test_plain_td_and_bc_only_variants_update():
    for changes in ({"distributional": False}, {"bc_only": True}):
        learner = make_learner(**changes)
        c0 = [p.clone() for p in learner.critic.parameters()]
        vec = learner.update(make_replay().sample(64, np.random.default_rng(6)), 1000)
        assert torch.isfinite(vec).all()
        moved = any((p != q).any() for p, q in zip(learner.critic.parameters(), c0, strict=True))
        assert moved != changes.get("bc_only", False)


def test_auto_precision_follows_the_cpu_and_emulated_bfloat16_warns(monkeypatch):
    from edriad_agent import runtime

    monkeypatch.setattr(runtime, "native_bfloat16", lambda: False)
    assert make_learner(precision="auto").precision == "float32"
    with pytest.warns(RuntimeWarning, match="without bfloat16 in hardware"):
        assert make_learner(precision="bfloat16").precision == "bfloat16"
    monkeypatch.setattr(runtime, "native_bfloat16", lambda: True)
    assert make_learner(precision="auto").precision == "bfloat16"
    with pytest.raises(ValueError, match="precision"):
        fast().replace(precision="float16")


@pytest.mark.filterwarnings("ignore:precision='bfloat16' on a CPU without")
def test_bfloat16_update_is_close_to_float32():
    a = make_learner()
    b = make_learner(precision="bfloat16")
    batch = make_replay().sample(64, np.random.default_rng(7))
    va, vb = a.update(batch, 1000), b.update(batch, 1000)
    assert torch.isfinite(vb).all()
    torch.testing.assert_close(va, vb, atol=0.05, rtol=0.05)


@pytest.mark.parametrize(
    "changes",
    [
        {},
        {"use_bc": False},
        {"use_classification": False, "use_progress": False},
        {"critic_layer_norm": True},
    ],
)
def test_hand_written_backward_equals_autograd(changes):
    from edriad_agent.fused import fused_update_gradients

    learner = make_learner(**changes)
    batch = make_replay().sample(64, np.random.default_rng(8))
    s = 300
    w_demo, w_ac = learner.weights(s)
    total, vec_auto = learner.compute_losses(batch, s)
    total.backward()
    auto = grads(learner.actor) + grads(learner.critic)
    vec_fused = fused_update_gradients(learner, batch, w_demo, w_ac)
    fused = grads(learner.actor) + grads(learner.critic)
    torch.testing.assert_close(vec_fused, vec_auto, atol=1e-6, rtol=1e-5)
    for a, f in zip(auto, fused, strict=True):
        # float rounding; LayerNorm's 1/std amplifies it, so there relative to the tensor's size
        atol = 1e-6 * float(a.abs().max()) if changes.get("critic_layer_norm") else 1e-7
        torch.testing.assert_close(f, a, atol=atol, rtol=1e-4)


@pytest.mark.parametrize("layer_norm", [False, True])
def test_bfloat16_hand_written_backward_is_as_close_to_float32_as_autocast(layer_norm):
    """The bfloat16 hand-written backward rounds no worse than autograd under bfloat16 autocast
    (both measured against float32 autograd, tensor by tensor); its gradients are float32."""
    from edriad_agent.fused import fused_update_gradients

    batch = make_replay().sample(64, np.random.default_rng(8))

    def autograd_grads(**changes):
        learner = make_learner(critic_layer_norm=layer_norm, fused_update=False, **changes)
        learner.attach_grads()
        total, vec = learner.compute_losses(batch, 300)
        total.backward()
        return grads(learner.actor) + grads(learner.critic), vec

    exact, vec_exact = autograd_grads()
    autocast, _ = autograd_grads(precision="bfloat16")
    learner = make_learner(critic_layer_norm=layer_norm)
    vec = fused_update_gradients(learner, batch, *learner.weights(300), torch.bfloat16)
    low = grads(learner.actor) + grads(learner.critic)
    torch.testing.assert_close(vec, vec_exact, atol=0.02, rtol=0.02)
    for a, f, b in zip(exact, low, autocast, strict=True):
        assert f.dtype == torch.float32
        err, err_autocast = float((f - a).norm() / a.norm()), float((b - a).norm() / a.norm())
        assert err <= 1.25 * err_autocast + 0.005, (err, err_autocast)


def test_bfloat16_target_copy_follows_the_targets():
    """The bfloat16 copy of the target networks kept between updates is renewed whenever the
    targets change: updates with it equal updates that rebuild it every time."""
    kept, rebuilt = make_learner(precision="bfloat16"), make_learner(precision="bfloat16")
    rb, rng = make_replay(), np.random.default_rng(11)
    period = kept.config.target_update_period
    for _ in range(2 * period + 3):
        batch = rb.sample(32, rng)
        rebuilt.low_precision_targets = None
        kept.update(batch, 300)
        rebuilt.update(batch, 300)
    assert kept.low_precision_targets is not None
    for a, b in zip(kept.critic.parameters(), rebuilt.critic.parameters(), strict=True):
        assert torch.equal(a, b)
    state = rebuilt.state_dict()
    kept.load_state_dict(state)  # new targets from outside: the copy goes
    assert kept.low_precision_targets is None


def test_update_survives_callers_zero_grad_set_to_none():
    learner = make_learner()
    naive = ReferenceLearner(learner)
    rb, rng = make_replay(), np.random.default_rng(9)
    for _ in range(3):
        learner.actor.zero_grad(set_to_none=True)
        learner.critic.zero_grad(set_to_none=True)
        batch = rb.sample(64, rng)
        learner.update(batch, 1000)
        naive.update(batch, 1000)
    for p, q in zip(learner.critic.parameters(), naive.critic.parameters(), strict=True):
        torch.testing.assert_close(p, q, atol=2e-5, rtol=1e-4)


# --- clipped double Q (not in the paper) ------------------------------------------------------


def test_clipped_double_q_targets_the_lower_critic_and_trains_both():
    from edriad_agent.losses import categorical_projection, distributional_td_loss, expected_q

    learner = make_learner(clipped_double_q=True)
    batch = make_replay().sample(64, np.random.default_rng(2))
    with torch.no_grad():  # make the second target critic pessimistic on every transition
        learner.target_critic2.layers[-1].bias[: learner.critic.value_dim] -= (
            3
            * torch.arange(learner.critic.value_dim, dtype=torch.float32)
            / learner.critic.value_dim
        )
    next_obs = learner.normalize(batch.next_obs)
    with torch.no_grad():
        a = learner.target_actor(next_obs)
        z1 = learner.target_critic(next_obs, a).value
        z2 = learner.target_critic2(next_obs, a).value
    assert (expected_q(z2, learner.atoms) < expected_q(z1, learner.atoms)).all()
    target = categorical_projection(
        torch.softmax(z2, -1), batch.reward, 0.95 * (1 - batch.terminated), learner.atoms
    )
    _, vec = learner.compute_losses(batch, env_steps=300)
    expected_td = distributional_td_loss(
        learner.critic(learner.normalize(batch.obs), batch.action).value, target
    )
    torch.testing.assert_close(vec[0], expected_td.detach())
    critic2_before = [p.clone() for p in learner.critic2.parameters()]
    actor_before = [p.clone() for p in learner.actor.parameters()]
    learner.update(batch, env_steps=300)
    assert all(
        not torch.equal(a, b)
        for a, b in zip(critic2_before, learner.critic2.parameters(), strict=True)
    )
    assert any(
        not torch.equal(a, b) for a, b in zip(actor_before, learner.actor.parameters(), strict=True)
    )


def test_clipped_double_q_second_critic_gets_no_actor_loss_and_is_checkpointed():
    """The second critic's gradient is its own TD and head losses only (L_AC goes through the
    first critic); its weights, target and optimiser survive a state_dict round trip."""
    learner = make_learner(clipped_double_q=True)
    batch = make_replay().sample(64, np.random.default_rng(3))
    s = 600
    learner.compute_gradients(batch, env_steps=s)
    got = [p.grad.clone() for p in learner.critic2.parameters()]
    w_demo = learner.weights(s)[0]
    alone = learner._second_critic_loss(
        batch, learner.normalize(batch.obs), _target(learner, batch), w_demo
    )
    expected = torch.autograd.grad(alone, list(learner.critic2.parameters()))
    for a, b in zip(got, expected, strict=True):
        torch.testing.assert_close(a, b)
    learner.update(batch, env_steps=s)
    other = make_learner(clipped_double_q=True)
    other.load_state_dict(learner.state_dict())
    for a, b in zip(learner.critic2.parameters(), other.critic2.parameters(), strict=True):
        torch.testing.assert_close(a, b)
    assert other.critic2_opt.state_dict()["state"]


def _target(learner, batch):
    from edriad_agent.losses import categorical_projection, expected_q

    next_obs = learner.normalize(batch.next_obs)
    with torch.no_grad():
        a = learner.target_actor(next_obs)
        z1 = learner.target_critic(next_obs, a).value
        z2 = learner.target_critic2(next_obs, a).value
        lower = expected_q(z1, learner.atoms) <= expected_q(z2, learner.atoms)
        z = torch.where(lower[:, None], z1, z2)
        return categorical_projection(
            torch.softmax(z, -1), batch.reward, 0.95 * (1 - batch.terminated), learner.atoms
        )


def test_layer_norm_critic_pair_pass_keeps_the_split_and_bounds_extrapolation():
    torch.manual_seed(4)
    critic = Critic(OBS, ACT, hidden=(16, 12, 8), num_atoms=7, layer_norm=True)
    obs, action = torch.randn(6, OBS), torch.rand(6, ACT) * 2 - 1
    pi = (torch.rand(6, ACT) * 2 - 1).requires_grad_(True)
    out = critic.forward_pair(obs, action, pi)
    (out.value[:6].square().sum() + out.value[6:].sum()).backward()
    paired = grads(critic)
    critic.zero_grad()
    critic(obs, action).value.square().sum().backward()  # the critic learns from (s, a) only
    for g, ref in zip(paired, grads(critic), strict=True):
        torch.testing.assert_close(g, ref)
    pi_ref = pi.detach().clone().requires_grad_(True)
    critic(obs, pi_ref).value.sum().backward()
    torch.testing.assert_close(pi.grad, pi_ref.grad)
    # an action a thousand times outside the data: the output stays bounded by the last layer
    last = critic.layers[-1]
    bound = torch.linalg.matrix_norm(last.weight, 2) * 8**0.5 + last.bias.norm()
    with torch.no_grad():
        far = critic(obs, action * 1000).value
        plain = Critic(OBS, ACT, hidden=(16, 12, 8), num_atoms=7)
        plain.load_state_dict(critic.state_dict())
        plain_far = plain(obs, action * 1000).value
    assert far.norm(dim=1).max() <= bound + 1e-4
    assert plain_far.norm(dim=1).max() > 3 * bound  # the plain critic grows with the action
    assert all(f.any(dim=1).all() for f in critic.hidden_activity(obs, action * 1000))


def test_layer_norm_learner_updates_with_the_hand_written_backward():
    learner = make_learner(critic_layer_norm=True)
    assert learner.critic.layer_norm and learner._fused
    rb, rng = make_replay(), np.random.default_rng(5)
    before = [p.clone() for p in learner.critic.parameters()]
    for _ in range(3):
        vec = learner.update(rb.sample(64, rng), env_steps=300)
    assert torch.isfinite(vec).all()
    assert any((a != b).any() for a, b in zip(before, learner.critic.parameters(), strict=True))
