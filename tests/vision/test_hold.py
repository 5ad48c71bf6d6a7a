import numpy as np
import pytest

from reward_vision import RewardHold, held_rewards


def test_held_rewards_pay_only_runs_of_hold_steps():
    rewards = np.array([1, 0, 1, 1, 0, 1, 1, 1, 1], np.float32)
    np.testing.assert_array_equal(held_rewards(rewards, 1), rewards)
    np.testing.assert_array_equal(held_rewards(rewards, 3), [0, 0, 0, 0, 0, 0, 0, 1, 1])
    assert not held_rewards(rewards, 5).any()


def test_reward_hold_counts_again_after_a_miss_and_a_reset():
    hold = RewardHold(2)
    assert [hold(r) for r in (1.0, 1.0, 0.0, 1.0)] == [0.0, 1.0, 0.0, 0.0]
    hold.reset()
    assert hold(1.0) == 0.0


@pytest.mark.parametrize("hold", [0, -1, 1.5, True, "2"])
def test_rejects_a_bad_hold(hold):
    with pytest.raises(ValueError, match="hold_steps must be a whole number"):
        held_rewards(np.ones(3), hold)


def test_rejects_more_than_one_episode():
    with pytest.raises(ValueError, match="1-D"):
        held_rewards(np.ones((2, 3)), 2)
