"""Replay of 1-step transitions: uniform sampling, never discards (paper, DDPG Details).

Each row holds ``obs, action, reward, next_obs, terminated`` and the per-transition flags
``expert`` (delta^e: 1 for demonstration transitions), ``positive`` (delta^c: 1 for transitions
of positive demonstrations) and ``progress`` (chi). All fields live in one preallocated float32
matrix that doubles when full, so a sample is one vectorised gather. Actions are stored in the
agent's normalised units; observations raw (normalised by the learner).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch
from torch import Tensor

from edriad_agent.demos import positive_progress


class Batch(NamedTuple):
    obs: Tensor
    action: Tensor
    reward: Tensor
    next_obs: Tensor
    terminated: Tensor
    expert: Tensor
    positive: Tensor
    progress: Tensor


class ReplayBuffer:
    def __init__(self, obs_dim: int, act_dim: int, initial_capacity: int = 4096):
        self.obs_dim, self.act_dim = obs_dim, act_dim
        o, a = obs_dim, act_dim
        # column layout of the storage matrix
        self._cols = {
            "obs": slice(0, o),
            "action": slice(o, o + a),
            "reward": slice(o + a, o + a + 1),
            "next_obs": slice(o + a + 1, 2 * o + a + 1),
            "terminated": slice(2 * o + a + 1, 2 * o + a + 2),
            "expert": slice(2 * o + a + 2, 2 * o + a + 3),
            "positive": slice(2 * o + a + 3, 2 * o + a + 4),
            "progress": slice(2 * o + a + 4, 2 * o + a + 5),
        }
        self.width = 2 * o + a + 5
        self._data = np.zeros((max(1, initial_capacity), self.width), dtype=np.float32)
        self._size = 0

    def __len__(self) -> int:
        return self._size

    def _reserve(self, n: int) -> None:
        need = self._size + n
        if need > self._data.shape[0]:
            cap = self._data.shape[0]
            while cap < need:
                cap *= 2
            grown = np.zeros((cap, self.width), dtype=np.float32)
            grown[: self._size] = self._data[: self._size]
            self._data = grown

    def add_batch(
        self,
        obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        next_obs: np.ndarray,
        terminated: np.ndarray,
        expert: np.ndarray | float = 0.0,
        positive: np.ndarray | float = 0.0,
        progress: np.ndarray | float = 0.0,
    ) -> None:
        obs = np.asarray(obs, dtype=np.float32).reshape(-1, self.obs_dim)
        n = obs.shape[0]
        self._reserve(n)
        rows = self._data[self._size : self._size + n]
        c = self._cols
        rows[:, c["obs"]] = obs
        rows[:, c["action"]] = np.asarray(action, dtype=np.float32).reshape(n, self.act_dim)
        rows[:, c["reward"]] = np.asarray(reward, dtype=np.float32).reshape(n, 1)
        rows[:, c["next_obs"]] = np.asarray(next_obs, dtype=np.float32).reshape(n, self.obs_dim)
        for name, value in (
            ("terminated", terminated),
            ("expert", expert),
            ("positive", positive),
            ("progress", progress),
        ):
            rows[:, c[name]] = np.broadcast_to(np.asarray(value, dtype=np.float32), (n,))[:, None]
        self._size += n

    def add(
        self, obs, action, reward, next_obs, terminated, expert=0.0, positive=0.0, progress=0.0
    ):
        """Add one transition."""
        self.add_batch(
            obs[None], np.asarray(action)[None], [reward], np.asarray(next_obs)[None],
            [float(terminated)], expert, positive, progress,
        )  # fmt: skip

    def mark_positive_demo(self, start: int, stop: int) -> None:
        """Relabel rows ``[start, stop)`` (one episode) as a positive demonstration: expert and
        positive flags 1, progress ``(t + 1) / T`` as for a demo."""
        if not 0 <= start < stop <= self._size:
            raise IndexError(f"rows [{start}, {stop}) outside the replay's {self._size}")
        c = self._cols
        rows = self._data[start:stop]
        rows[:, c["expert"]] = 1.0
        rows[:, c["positive"]] = 1.0
        rows[:, c["progress"]] = positive_progress(stop - start)[:, None]

    def field(self, name: str) -> np.ndarray:
        """A view of one field over the stored transitions (squeezed for scalar fields)."""
        col = self._data[: self._size, self._cols[name]]
        return col[:, 0] if col.shape[1] == 1 and name not in ("obs", "action", "next_obs") else col

    def sample(self, batch_size: int, rng: np.random.Generator) -> Batch:
        if self._size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        idx = rng.integers(0, self._size, size=batch_size)
        rows = torch.from_numpy(self._data[idx])
        c = self._cols
        return Batch(
            obs=rows[:, c["obs"]],
            action=rows[:, c["action"]],
            reward=rows[:, c["reward"].start],
            next_obs=rows[:, c["next_obs"]],
            terminated=rows[:, c["terminated"].start],
            expert=rows[:, c["expert"].start],
            positive=rows[:, c["positive"].start],
            progress=rows[:, c["progress"].start],
        )

    def state_dict(self) -> dict:
        return {
            "obs_dim": self.obs_dim,
            "act_dim": self.act_dim,
            "data": self._data[: self._size].copy(),
        }

    @classmethod
    def from_state_dict(cls, state: dict) -> ReplayBuffer:
        buf = cls(int(state["obs_dim"]), int(state["act_dim"]), max(1, len(state["data"])))
        data = np.asarray(state["data"], dtype=np.float32)
        buf._data[: len(data)] = data
        buf._size = len(data)
        return buf
