"""Process-wide CPU settings for learning: torch's thread count and glibc's allocator."""

from __future__ import annotations

import ctypes
import os
import warnings

import torch


def set_torch_threads(n: int) -> int:
    """Set torch's intra-op threads; returns the number.

    0 means ``OMP_NUM_THREADS`` when it is set (Ray sets it to a trial's reserved CPUs, so two
    trials sharing two cores do not each start two spinning threads), else the cores this process
    may use."""
    if n <= 0 and os.environ.get("OMP_NUM_THREADS", "").isdigit():
        n = int(os.environ["OMP_NUM_THREADS"])
    if n <= 0:
        try:
            n = len(os.sched_getaffinity(0))
        except AttributeError:  # pragma: no cover - non-Linux
            n = os.cpu_count() or 1
    if torch.get_num_threads() != n:
        torch.set_num_threads(n)
    return n


_ALLOCATOR_TUNED = False


def tune_cpu_allocator() -> bool:
    """Keep large freed blocks in glibc's heap (mmap threshold 256 MiB, no trimming below 1 GiB).

    By default glibc serves blocks over ~128 KiB with mmap and unmaps them on free, so every
    learning update would fault in its ~20 MB of activations and gradients again. Returns whether
    the settings were applied (only on glibc).
    """
    global _ALLOCATOR_TUNED
    if _ALLOCATOR_TUNED:
        return True
    try:
        libc = ctypes.CDLL("libc.so.6")
        m_trim_threshold, m_mmap_threshold = -1, -3
        ok = libc.mallopt(m_mmap_threshold, 256 << 20) == 1
        ok = ok and libc.mallopt(m_trim_threshold, 1 << 30) == 1
    except (OSError, AttributeError):
        return False
    _ALLOCATOR_TUNED = ok
    return ok


def _cpu_probe(name: str) -> bool:
    """One of torch's CPU feature probes (``torch.cpu._is_amx_tile_supported`` and the like);
    False where this torch build lacks it."""
    probe = getattr(getattr(torch, "cpu", None), name, None)
    try:
        return bool(probe()) if probe is not None else False
    except RuntimeError:  # pragma: no cover - a torch build whose probe cannot run
        return False


def native_bfloat16() -> bool:
    """Whether this CPU multiplies bfloat16 matrices in hardware (AMX or AVX512-BF16), where
    ``precision="bfloat16"`` makes the learning updates faster; elsewhere it is emulated and
    slower than float32."""
    return amx() or _cpu_probe("_is_avx512_bf16_supported")


def amx() -> bool:
    """Whether this CPU has AMX tiles, where bfloat16 updates run fastest: an update of the
    LayerNorm critic's agent took 8.9 ms there against 13.7 ms on a CPU with AVX512-BF16 alone
    (``benchmarks/learner_speed.py``)."""
    return _cpu_probe("_is_amx_tile_supported")


def update_precision(precision: str) -> str:
    """The precision the learning updates run in for the config's ``precision``: ``auto`` is
    bfloat16 where the CPU has it in hardware, else float32. Warns when bfloat16 is asked for
    on a CPU that would emulate it."""
    native = native_bfloat16()
    if precision == "auto":
        return "bfloat16" if native else "float32"
    if precision == "bfloat16" and not native:
        warnings.warn(
            "precision='bfloat16' on a CPU without bfloat16 in hardware (no AMX or AVX512-BF16): "
            "its matrix products are emulated, about 18x slower than float32 on an AVX2 CPU; "
            "use precision='float32' or 'auto'",
            RuntimeWarning,
            stacklevel=3,
        )
    return precision
