"""How many torch threads a run takes when the config leaves it to the machine, and whether
its CPU multiplies bfloat16 natively."""

import os
from pathlib import Path

import pytest
import torch

from edriad_agent.runtime import amx, native_bfloat16, set_torch_threads


@pytest.mark.skipif(not hasattr(os, "sched_getaffinity"), reason="Linux: the CPU affinity")
def test_zero_threads_follows_omp_num_threads(monkeypatch):
    before = torch.get_num_threads()
    cores = len(os.sched_getaffinity(0))  # the cores this process may use
    try:
        monkeypatch.setenv("OMP_NUM_THREADS", str(cores + 1))  # tells apart the two sources
        assert set_torch_threads(0) == cores + 1
        assert torch.get_num_threads() == cores + 1
        monkeypatch.setenv("OMP_NUM_THREADS", "1")
        assert set_torch_threads(0) == 1
        assert torch.get_num_threads() == 1
        monkeypatch.delenv("OMP_NUM_THREADS")
        assert set_torch_threads(0) == cores
        assert torch.get_num_threads() == cores
        monkeypatch.setenv("OMP_NUM_THREADS", "1")
        assert set_torch_threads(3) == 3  # an explicit count wins over the variable
        assert torch.get_num_threads() == 3
    finally:
        torch.set_num_threads(before)


def test_native_bfloat16_agrees_with_the_cpu_flags():
    """On Linux the kernel lists the CPU's instruction sets; bfloat16 is native with either."""
    cpuinfo = Path("/proc/cpuinfo")
    if not cpuinfo.exists():
        pytest.skip("no /proc/cpuinfo")
    flags = set()
    for line in cpuinfo.read_text().splitlines():
        if line.startswith("flags"):
            flags |= set(line.split(":", 1)[1].split())
    assert native_bfloat16() == bool(flags & {"amx_tile", "avx512_bf16"})
    assert amx() == ("amx_tile" in flags)
