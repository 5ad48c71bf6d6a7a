"""The admittance layer's law, ``v = v_a - sigma * tau`` (insertion_envs.admittance)."""

from __future__ import annotations

import numpy as np
import pytest

from insertion_envs.admittance import DEFAULT_COMPLIANCE, admittance_velocity
from insertion_envs.base_env import MAX_JOINT_VELOCITY


def test_the_command_is_the_agents_velocity_less_sigma_times_the_torque():
    agent = np.array([0.1, -0.1, 0.05, 0.0, 0.0, 0.0, 0.02])
    torque = np.array([1.0, -2.0, 0.5, 3.0, 0.0, -1.0, 0.4])
    before = (agent.copy(), torque.copy())
    command = admittance_velocity(agent, torque, 0.05)
    # worked by hand, joint by joint: 0.1 - 0.05, -0.1 + 0.1, 0.05 - 0.025, 0 - 0.15, ...
    expected = np.array([0.05, 0.0, 0.025, -0.15, 0.0, 0.05, 0.0])
    np.testing.assert_allclose(command, expected, rtol=0, atol=1e-15)
    assert command.shape == (7,)
    np.testing.assert_array_equal(agent, before[0])  # the inputs are left as they were
    np.testing.assert_array_equal(torque, before[1])


def test_no_torque_or_no_compliance_passes_the_agents_velocity_through():
    agent = np.array([0.1, -0.03, 0.0, 0.07, -0.1, 0.01, 0.05])
    np.testing.assert_array_equal(admittance_velocity(agent, np.zeros(7), 0.05), agent)
    np.testing.assert_array_equal(admittance_velocity(agent, np.full(7, 40.0), 0.0), agent)


def test_the_command_yields_to_the_torque_and_scales_with_sigma():
    agent, torque = np.zeros(7), np.array([1.0, -1.0, 2.0, 0.0, 0.0, 0.0, 0.0])
    # a joint pushed one way (positive torque) gives way the other, in proportion
    np.testing.assert_allclose(admittance_velocity(agent, torque, 0.02), -0.02 * torque, atol=0)
    np.testing.assert_allclose(
        admittance_velocity(agent, torque, 0.04), 2 * admittance_velocity(agent, torque, 0.02)
    )


def test_a_full_speed_push_is_at_rest_where_sigma_tau_equals_the_speed():
    """The documented settling point: 2 N m for a 0.1 rad/s push at the default compliance."""
    settle = MAX_JOINT_VELOCITY / DEFAULT_COMPLIANCE
    assert settle == pytest.approx(2.0)
    agent = np.full(7, MAX_JOINT_VELOCITY) * np.array([1, -1, 1, -1, 1, -1, 1])
    np.testing.assert_allclose(
        admittance_velocity(agent, agent / DEFAULT_COMPLIANCE, DEFAULT_COMPLIANCE), 0.0, atol=1e-15
    )
    # a little below the settling torque the joint still moves forward, above it backs off
    below = admittance_velocity(agent, 0.9 * agent / DEFAULT_COMPLIANCE, DEFAULT_COMPLIANCE)
    above = admittance_velocity(agent, 1.1 * agent / DEFAULT_COMPLIANCE, DEFAULT_COMPLIANCE)
    assert np.all(np.sign(below) == np.sign(agent)) and np.all(np.sign(above) == -np.sign(agent))
