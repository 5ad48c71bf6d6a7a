"""The 100 Hz admittance layer between the agent and the arm (paper, Experimental setup).

The agent's joint velocities are never sent to the arm as they are: every 10 ms the layer reads
the joint torques caused by contact and yields to them,

    v = v_a - sigma * tau,

with ``v_a`` the agent's velocity (rad/s), ``tau`` the gravity-compensated joint torque (N m) and
``sigma`` the compliance (rad/s per N m). Pushing against an obstacle at speed ``v_a`` settles
where ``sigma * tau = v_a``: a joint pushing steadily holds its contact torque at ``|v_a| /
sigma``, however long the push, instead of growing until the servo saturates. This holds for
contact anywhere on the arm. While the plug bounces on first touch the torques can overshoot
that (measured on the peg's full-speed push into the socket face: 2.95 N m over the first steps
against 2 N m, then at most 1.71 N m once it settled; tests/envs/test_peg_physics.py).
"""

from __future__ import annotations

import numpy as np

#: Default compliance sigma (rad/s per N m): a full-speed push (0.1 rad/s) settles at 2 N m.
DEFAULT_COMPLIANCE = 0.05
RATE_HZ = 100.0


def admittance_velocity(
    agent_velocity: np.ndarray, joint_torque: np.ndarray, compliance: float
) -> np.ndarray:
    """Joint velocity sent to the arm: ``v_a - sigma * tau``."""
    return agent_velocity - compliance * joint_torque
