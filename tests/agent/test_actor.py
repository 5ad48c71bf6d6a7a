"""Acting: exploration noise and action scaling."""

from __future__ import annotations

import numpy as np
import pytest

from edriad_agent import ExplorationNoise
from edriad_agent.networks import ActionScaler


@pytest.mark.parametrize("kind", ["gaussian", "ou"])
def test_noise_std_and_correlation(kind):
    noise = ExplorationNoise(kind, 0.2, act_dim=2, theta=0.15)
    rng = np.random.default_rng(0)
    x = np.array([noise.sample(rng) for _ in range(20000)])
    assert x.std() == pytest.approx(0.2, rel=0.1)
    lag1 = np.corrcoef(x[:-1, 0], x[1:, 0])[0, 1]
    if kind == "gaussian":
        assert abs(lag1) < 0.05
    else:
        assert lag1 == pytest.approx(0.85, abs=0.05)  # 1 - theta
    noise.reset()
    assert (noise.state == 0).all()
    assert (ExplorationNoise("none", 0.2, 2).sample(rng) == 0).all()
    with pytest.raises(ValueError):
        ExplorationNoise("pink", 0.2, 2)


def test_action_scaler_round_trip_and_bounds():
    s = ActionScaler(np.array([-0.1, 0.0]), np.array([0.1, 2.0]))
    np.testing.assert_allclose(s.to_env(np.array([-1.0, 1.0])), [-0.1, 2.0])
    np.testing.assert_allclose(s.to_env(np.array([5.0, -5.0])), [0.1, 0.0])  # clipped to the Box
    a = np.array([0.05, 0.5])
    np.testing.assert_allclose(s.to_env(s.to_agent(a)), a)
    with pytest.raises(ValueError, match="finite"):
        ActionScaler(np.array([-np.inf]), np.array([1.0]))
