"""Milliseconds per EDRIAD learning update at the paper's config, beside a plain reference.

Paper config: batch 256, actor 600-400-7, critic 800-600-60-60 (+ heads), 32-d observations, all
losses on (S = 1000: actor-critic ramp 1, demo weight exp(-2)). The reference
(``edriad_agent.reference``) is the update written plainly: separate critic passes for L_critic
and L_AC, ``autograd.grad`` per network, per-parameter Adam. Both start from identical weights
and see identical batches; the final gradients, losses and final parameters must agree within
float tolerance (see the end of ``main``). Timing interleaves blocks of the two and reports
medians (the machine may be shared), beside blocks of the bfloat16 mode and of the LayerNorm
critic (float32 and bfloat16; not in the paper, the critic of the headline runs). Beside them,
the floor this CPU sets: the update's own matrix products (recorded from one update, 29 at the
paper's config), replayed alone on contiguous float32 operands (``products_alone_ms``).
Writes benchmarks/results/learner_speed.json.

    .venv/bin/python benchmarks/learner_speed.py [--blocks 15] [--per-block 10]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np
import torch
from torch.utils._python_dispatch import TorchDispatchMode

from edriad_agent import Learner, ReplayBuffer, paper
from edriad_agent.reference import ReferenceLearner
from edriad_agent.runtime import native_bfloat16, set_torch_threads

OBS_DIM, ACT_DIM, ENV_STEPS = 32, 7, 1000
RESULT = Path(__file__).resolve().parent / "results" / "learner_speed.json"


def make_replay(n: int = 20_000, seed: int = 0) -> ReplayBuffer:
    rng = np.random.default_rng(seed)
    rb = ReplayBuffer(OBS_DIM, ACT_DIM)
    expert = rng.uniform(size=n) < 0.3
    positive = expert & (rng.uniform(size=n) < 0.5)
    rb.add_batch(
        rng.normal(size=(n, OBS_DIM)), rng.uniform(-1, 1, (n, ACT_DIM)), rng.uniform(size=n) < 0.1,
        rng.normal(size=(n, OBS_DIM)), rng.uniform(size=n) < 0.05, expert, positive,
        rng.uniform(size=n) * positive,
    )  # fmt: skip
    return rb


def cpu_model() -> str:
    """The CPU's model name (Linux), for figures that depend on its instruction set."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def params(obj) -> list[torch.Tensor]:
    nets = (obj.actor, obj.critic, obj.target_actor, obj.target_critic)
    return [p.detach() for net in nets for p in net.parameters()]


def time_block(learner, batches) -> float:
    t0 = time.perf_counter()
    for b in batches:
        learner.update(b, ENV_STEPS)
    return (time.perf_counter() - t0) / len(batches) * 1e3


class _RecordProducts(TorchDispatchMode):
    """Records the shapes of every matrix product run under it (mm and addmm, ATen level)."""

    def __init__(self):
        super().__init__()
        self.shapes: list[tuple[int, int, int]] = []  # (rows, inner, columns)

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        packet = getattr(func, "overloadpacket", None)
        if packet in (torch.ops.aten.mm, torch.ops.aten.addmm):
            a, b = (args[0], args[1]) if packet is torch.ops.aten.mm else (args[1], args[2])
            self.shapes.append((a.shape[0], a.shape[1], b.shape[1]))
        return func(*args, **(kwargs or {}))


def matmul_floor(learner, batch, repeats: int = 20) -> dict:
    """The update's own matrix products, replayed alone back to back on fresh float32 operands:
    what this CPU needs for the arithmetic of one update, before anything else it does."""
    recorder = _RecordProducts()
    with recorder:
        learner.update(batch, ENV_STEPS)
    operands = [(torch.randn(m, k), torch.randn(k, n)) for m, k, n in recorder.shapes]
    gflop = sum(2 * m * k * n for m, k, n in recorder.shapes) / 1e9
    for a, b in operands:  # warm-up
        a.mm(b)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for a, b in operands:
            a.mm(b)
        times.append(time.perf_counter() - t0)
    ms = statistics.median(times) * 1e3
    return {
        "products_per_update": len(recorder.shapes),
        "gflop_per_update": round(gflop, 3),
        "products_alone_ms": round(ms, 3),
        "products_alone_gflop_per_s": round(gflop / ms * 1e3, 1),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--blocks", type=int, default=15)
    ap.add_argument("--per-block", type=int, default=10)
    ap.add_argument("--check-updates", type=int, default=12)
    ap.add_argument("--threads", type=int, default=0, help="torch threads (0: all cores)")
    ap.add_argument("--out", type=Path, default=RESULT)
    args = ap.parse_args()
    threads = set_torch_threads(args.threads)
    config = paper()
    rb, rng = make_replay(), np.random.default_rng(1)
    batches = [rb.sample(config.batch_size, rng) for _ in range(args.per_block)]

    # correctness: identical start, identical batches, compare all parameters afterwards
    torch.manual_seed(0)
    learner = Learner(
        OBS_DIM, ACT_DIM, config, torch.randn(OBS_DIM) * 0.1, torch.rand(OBS_DIM) + 0.5
    )
    reference = ReferenceLearner(learner)
    # (1) gradients and losses of one update, relative to each tensor's largest entry
    b0 = rb.sample(config.batch_size, rng)
    vec = learner.compute_gradients(b0, ENV_STEPS)  # the exact path of Learner.update
    ref_cg, ref_ag, (ref_cl, ref_al) = reference.gradients(b0, ENV_STEPS)
    mine = [p.grad for p in learner.critic.parameters()] + [
        p.grad for p in learner.actor.parameters()
    ]
    grad_rel_diff = max(
        ((g - r).abs().max() / r.abs().max().clamp(min=1e-12)).item()
        for g, r in zip(mine, [*ref_cg, *ref_ag], strict=True)
    )
    loss_abs_diff = max(abs(vec[5].item() - ref_cl.item()), abs(vec[6].item() - ref_al.item()))
    learner.critic.zero_grad(set_to_none=True)
    learner.actor.zero_grad(set_to_none=True)
    # (2) parameters after several full updates (optimiser steps, a target copy)
    check = [rb.sample(config.batch_size, rng) for _ in range(args.check_updates)]
    for b in check:
        learner.update(b, ENV_STEPS)
        reference.update(b, ENV_STEPS)
    max_abs_diff = max(
        (p - q).abs().max().item() for p, q in zip(params(learner), params(reference), strict=True)
    )

    # timing: interleaved blocks after a warm-up; beside the paper's agent, the bfloat16 mode
    # and the LayerNorm critic (not in the paper; what the headline runs use) in both precisions
    others = {
        "bf16": config.replace(precision="bfloat16"),
        "layer_norm": config.replace(critic_layer_norm=True),
        "layer_norm_bf16": config.replace(critic_layer_norm=True, precision="bfloat16"),
    }
    learners = {"fast": learner, "ref": reference}
    learners |= {name: Learner(OBS_DIM, ACT_DIM, cfg) for name, cfg in others.items()}
    for lrn in learners.values():
        time_block(lrn, batches)
    ms: dict[str, list[float]] = {name: [] for name in learners}
    for _ in range(args.blocks):
        for name, lrn in learners.items():
            ms[name].append(time_block(lrn, batches))
    fast_ms, ref_ms, bf16_ms = ms["fast"], ms["ref"], ms["bf16"]
    floor = matmul_floor(learner, batches[0])
    result = {
        "ms_per_update": round(statistics.median(fast_ms), 3),
        "reference_ms_per_update": round(statistics.median(ref_ms), 3),
        "speedup": round(statistics.median(ref_ms) / statistics.median(fast_ms), 3),
        "max_abs_diff": max_abs_diff,
        "grad_max_rel_diff": grad_rel_diff,
        "loss_max_abs_diff": loss_abs_diff,
        "bf16_ms_per_update": round(statistics.median(bf16_ms), 3),
        "ms_per_update_min": round(min(fast_ms), 3),
        "reference_ms_per_update_min": round(min(ref_ms), 3),
        "bf16_ms_per_update_min": round(min(bf16_ms), 3),
        "layer_norm_ms_per_update": round(statistics.median(ms["layer_norm"]), 3),
        "layer_norm_bf16_ms_per_update": round(statistics.median(ms["layer_norm_bf16"]), 3),
        **floor,
        "device": f"cpu ({platform.processor() or platform.machine()})",
        "cpu_model": cpu_model(),
        "native_bfloat16": native_bfloat16(),
        "torch_threads": threads,
        "torch_version": torch.__version__,
        "batch_size": config.batch_size,
        "precision": "float32",
        "updates_checked": args.check_updates,
        "timed_updates_each": args.blocks * args.per_block,
        "load_average_1min": round(os.getloadavg()[0], 2),
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))
    # Float tolerance. Gradients and losses of one update agree to rounding (relative 1e-4).
    # Parameters after several Adam steps: Adam divides by the running gradient scale, so entries
    # whose gradient is ~0 move by up to ~lr on rounding-level differences; allow half the
    # critic's learning rate there.
    if grad_rel_diff > 1e-4 or loss_abs_diff > 1e-4 or max_abs_diff > 0.5 * config.critic_lr:
        raise SystemExit(
            f"package update differs from the reference: grad {grad_rel_diff}, "
            f"loss {loss_abs_diff}, params {max_abs_diff}"
        )


if __name__ == "__main__":
    main()
