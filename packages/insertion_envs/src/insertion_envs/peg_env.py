"""Peg insertion: a round plug into a round hole with 0.5 mm diametral clearance."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from insertion_envs.base_env import InsertionEnv
from insertion_envs.plugs import RoundPlug, add_round_plug
from insertion_envs.sockets import RoundHole, add_round_hole

PLUG = RoundPlug()
HOLE = RoundHole()
#: Depth (m) of the plug tip below the opening, inside the bore, that counts as inserted.
SUCCESS_DEPTH = 0.015


class PegInsertEnv(InsertionEnv):
    """
    ## Description
    A Franka Panda holds a round plug (10 mm diameter) about 5 cm above a socket with a round
    hole (10.5 mm: 0.5 mm diametral clearance, 25 mm deep). The socket stands on a pan-tilt
    unit whose pose is drawn at each reset, so the opening moves by 2-4 cm (``Random``). The
    robot senses only its joints and a 128x128 camera on its hand; it must find the hole and
    insert the plug. This is the peg task of Vecerik et al. (2019), "A Practical Approach to
    Insertion with Variable Socket Position Using Deep Reinforcement Learning".

    ## Action Space
    ``Box(-0.1, 0.1, (7,), float32)``: joint velocities (rad/s) of the seven arm joints, held
    for 0.2 s (5 Hz). Values outside the bounds are clipped; an action of the wrong shape or
    with NaN/inf raises ``ValueError``. The velocities go through a 100 Hz admittance layer,
    ``v = v_a - sigma * tau`` (``compliance`` = sigma), into a joint-velocity servo.

    ## Observation Space
    ``Dict``:
    - ``"state"``: ``Box(-inf, inf, (24,), float64)``: joint positions (7, rad), joint
      velocities (7, rad/s), gravity-compensated joint torques (7, N m), end-effector
      position (3, m, world frame, from the arm's kinematics).
    - ``"image"``: ``Box(0, 255, (128, 128, 3), uint8)``: RGB from the wrist camera, which sees
      the plug tip and the socket (absent with ``use_camera=False``).

    ## Rewards
    Sparse: 1.0 on the step that inserts the plug (ground truth), else 0.0. (With
    ``terminate_on_success=False``, 1.0 on every step the plug is inserted.)

    ## Starting State
    Joints at a pose with the plug tip 5 cm above the nominal opening and the plug vertical,
    plus uniform noise of +-``joint_noise`` rad per joint. Socket pan and tilt uniform in
    ``pan_range`` and ``tilt_range`` (or ``options={"socket_pose": {"pan": p, "tilt": t}}``).

    ## Episode End
    - Termination on success: the plug tip 15 mm or more below the opening inside the bore
      (``info["terminated_by"] == "success"``).
    - Termination for safety: the plug tip leaves the workspace box (+-8 cm sideways,
      +-10 cm in height around the nominal opening; ``"workspace"``), the plug tilts more than
      ``max_tilt`` from vertical (``"orientation"``), the tip goes more than 3 mm below the
      socket's face outside the socket block (``"beside_socket"``: lowered past its edge), or
      the physics becomes unstable (``"unstable"``).
    - Truncation after 40 steps (8 s), by the ``TimeLimit`` of the registered ids.

    ``info`` holds ``is_success``, ``inserted``, ``terminated_by``, ``socket_pose``
    (``pan``, ``tilt``, opening ``position``), ``insertion_depth`` (m, tip below the opening
    along the socket axis), ``radial_offset`` (m, tip from the axis), ``max_joint_torque``
    (N m) and ``max_contact_force`` (N, on the plug) over the step.

    ## Arguments
    ``gym.make("PegInsertRandom-v0", compliance=0.05, joint_noise=0.005, use_camera=True,
    image_size=128, pan_range=(-0.2, 0.2), tilt_range=(-0.05, 0.05),
    workspace_half_extent=(0.08, 0.08, 0.10), max_tilt=0.35, terminate_on_success=True,
    timestep=0.001, render_mode=None)``. ``terminate_on_success=False`` lets an episode go on
    after the insertion (recording demos that hold the plug in, for the reward classifiers).
    ``Fixed``: pan = tilt = 0; ``LessRandom``: pan +-0.1, tilt +-0.05;
    ``Random``: pan +-0.2, tilt +-0.05 (rad).

    ## Version History
    - v0: initial release.
    """

    socket_face_half_extent = (HOLE.half_width, HOLE.half_width)

    @classmethod
    def _add_plug(cls, spec: mujoco.MjSpec, body: mujoco.MjsBody) -> None:
        add_round_plug(spec, body, PLUG)

    @classmethod
    def _add_socket(cls, body: mujoco.MjsBody) -> None:
        add_round_hole(body, HOLE)

    def _insertion_state(self) -> dict[str, Any]:
        local = self.tip_in_socket_frame()
        depth = float(-local[2])
        radial = float(np.hypot(local[0], local[1]))
        inserted = depth >= SUCCESS_DEPTH and radial < HOLE.radius
        return {
            "is_success": inserted,
            "inserted": inserted,
            "insertion_depth": depth,
            "radial_offset": radial,
        }
