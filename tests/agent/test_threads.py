"""How many torch threads a run takes when the config leaves it to the machine."""

import torch

from edriad_agent.runtime import set_torch_threads


def test_zero_threads_follows_omp_num_threads(monkeypatch):
    before = torch.get_num_threads()
    try:
        monkeypatch.setenv("OMP_NUM_THREADS", "1")
        assert set_torch_threads(0) == 1
        assert torch.get_num_threads() == 1
        monkeypatch.delenv("OMP_NUM_THREADS")
        assert set_torch_threads(0) >= 1
        assert set_torch_threads(3) == 3
    finally:
        torch.set_num_threads(before)
