"""Observation normalisation from the demonstrations (paper, DDPG Details).

The paper offsets the joint and end-effector positions to zero mean and scales each input type
(positions, velocities, torques, effector position, visual features) to a similar scale. Here the
observation is split into consecutive input groups (``obs_groups``, e.g. (7, 7, 7, 3, 8)):

- offset: for groups flagged in ``obs_offset_groups``, the demonstrations' mean per dimension;
  0 for the others;
- scale: one number per group, the root-mean-square of ``x - offset`` over the group's dimensions
  and all demonstration observations (the group's standard deviation when offset), floored at
  ``min_scale``.

``normalized = (x - offset) / scale``, clipped to ``[-clip, clip]`` when ``clip`` is set (not in
the paper; ``EDRIADConfig.obs_clip``). Default: one group per dimension, every group offset
(per-dimension standardisation), no clipping.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


class ObservationNormalizer:
    def __init__(self, offset: np.ndarray, scale: np.ndarray, clip: float | None = None):
        self.offset = np.asarray(offset, dtype=np.float32).copy()
        self.scale = np.asarray(scale, dtype=np.float32).copy()
        self.clip = None if clip is None else float(clip)
        if self.offset.shape != self.scale.shape or self.offset.ndim != 1:
            raise ValueError("offset and scale must be 1-D arrays of the same length")
        if not np.all(self.scale > 0):
            raise ValueError("scale must be positive")
        if self.clip is not None and not self.clip > 0:
            raise ValueError(f"clip must be positive, got {self.clip}")

    @property
    def dim(self) -> int:
        return int(self.offset.shape[0])

    @classmethod
    def identity(cls, dim: int, clip: float | None = None) -> ObservationNormalizer:
        return cls(np.zeros(dim), np.ones(dim), clip)

    @classmethod
    def from_observations(
        cls,
        observations: np.ndarray,
        groups: Sequence[int] | None = None,
        offset_groups: Sequence[bool] | None = None,
        min_scale: float = 1e-3,
        clip: float | None = None,
    ) -> ObservationNormalizer:
        obs = np.asarray(observations, dtype=np.float64)
        if obs.ndim != 2 or obs.shape[0] == 0:
            raise ValueError(f"need a non-empty (N, obs_dim) array, got shape {obs.shape}")
        dim = obs.shape[1]
        groups = tuple(groups) if groups is not None else (1,) * dim
        if sum(groups) != dim:
            raise ValueError(
                f"obs_groups {groups} sum to {sum(groups)}, but observations have {dim} dims"
            )
        flags = tuple(offset_groups) if offset_groups is not None else (True,) * len(groups)
        if len(flags) != len(groups):
            raise ValueError("obs_offset_groups must have one flag per group")
        mean = obs.mean(axis=0)
        offset = np.zeros(dim)
        scale = np.ones(dim)
        start = 0
        for size, flag in zip(groups, flags, strict=True):
            sl = slice(start, start + size)
            if flag:
                offset[sl] = mean[sl]
            rms = float(np.sqrt(np.mean((obs[:, sl] - offset[sl]) ** 2)))
            scale[sl] = max(rms, min_scale)
            start += size
        return cls(offset, scale, clip)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        x = (np.asarray(obs, dtype=np.float32) - self.offset) / self.scale
        if self.clip is not None:
            x = np.clip(x, -self.clip, self.clip)
        return x.astype(np.float32)

    def state_dict(self) -> dict:
        state = {"offset": self.offset.copy(), "scale": self.scale.copy()}
        if self.clip is not None:
            state["clip"] = self.clip
        return state

    @classmethod
    def from_state_dict(cls, state: dict) -> ObservationNormalizer:
        return cls(np.asarray(state["offset"]), np.asarray(state["scale"]), state.get("clip"))
