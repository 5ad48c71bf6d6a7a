"""Scripted positive demonstrator: approach, search and insert like a careful human.

A person teaching with a 6-D mouse knows where the socket is only roughly (they see it, a few
mm off), so they do not fly straight in as :class:`~insertion_envs.controllers.PrivilegedInserter`
does. They come above where they believe the hole is, lower the plug until it touches, feel
around for the hole while pressing lightly, and push in once it drops. This demonstrator does
the same from a *belief* of the socket pose: the true pose (read from the simulator) plus a
noise drawn at each reset (:class:`PoseNoise`). It acts only through twists sent through the
teleoperation core (:class:`~insertion_envs.demos.teleop.CartesianTeleop`), exactly the path a
human demonstration takes. It senses what a teleoperating person senses: where the tip is
(the arm's kinematics) and that it has stopped moving (contact); never the true pose after
reset, nor whether the insertion succeeded.

Phases: ``approach`` (to ``approach_height`` above the believed opening, aligned with the
believed axis) -> ``descend`` (slowly, until the tip stops: contact) -> ``search`` (an
Archimedean spiral around the believed centre while pressing, until the tip drops past the
surface it rests on) -> ``insert`` (down the axis, laterally compliant).

By default the belief holds the socket's tilt, within ``PoseNoise.axis_std``, so the plug goes in
square to the bore. A policy cannot see a tilt of a few degrees (docs/RESULTS.md), and a plug
held square to the world jams part-way into a tilted socket (the 0.5 mm clearance over its
lean). With ``sees_tilt=False`` the demonstrator takes the socket as level, as the policy must,
and with ``turn_compliance`` it gives way to the twist it feels from the bore's walls during
the insertion (the contact moment about the tip, from the joint torques the policy observes
too), turning the plug with the hole: a demonstration of what the policy can do.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from insertion_envs.base_env import InsertionEnv
from insertion_envs.controllers import aligned_orientation
from insertion_envs.demos.teleop import CartesianTeleop, pose_twist
from insertion_envs.kinematics import axis_angle_rotation


@dataclass(frozen=True)
class PoseNoise:
    """How wrong the demonstrator's belief of the socket pose is, drawn once per episode.

    Attributes:
        position_std: std (m) of the error of the believed opening, per lateral axis of the
            socket frame (a person's visual estimate).
        position_max: the lateral error is clipped to this radius (m).
        height_std: std (m) of the error along the socket axis.
        axis_std: std (rad) of the error of the believed socket axis, per tilt direction.
        yaw_std: std (rad) of the error of the believed turn of the socket about its axis
            (used only for parts that are not round, such as the clip).
    """

    position_std: float = 0.001
    position_max: float = 0.002
    height_std: float = 0.001
    axis_std: float = 0.005
    yaw_std: float = 0.01

    def sample(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Lateral-and-height error (3,), socket frame; axis tilt error (2,), rad."""
        lateral = rng.normal(0.0, self.position_std, 2)
        radius = np.linalg.norm(lateral)
        if radius > self.position_max:
            lateral *= self.position_max / radius
        error = np.array([lateral[0], lateral[1], rng.normal(0.0, self.height_std)])
        return error, rng.normal(0.0, self.axis_std, 2)


def believed_socket(
    env: InsertionEnv, position_error: np.ndarray, axis_error: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Believed opening position and axis: the true ones, perturbed."""
    opening, frame = env.socket_frame()
    position = opening + frame @ position_error
    axis = frame @ np.array([axis_error[0], axis_error[1], 1.0])
    return position, axis / np.linalg.norm(axis)


def socket_basis(axis: np.ndarray, socket_x: np.ndarray | None = None) -> np.ndarray:
    """Columns x, y, z: an orthonormal frame with z along ``axis`` (the lateral plane is x-y);
    given ``socket_x``, x is that direction made square to the axis (the socket's own frame)."""
    if socket_x is None:
        helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        x = np.cross(helper, axis)
    else:
        x = socket_x - axis * (socket_x @ axis)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(axis, x), axis])


def is_keyed(env: InsertionEnv) -> bool:
    """Whether the plug must be turned with the socket about its axis (not round: the clip)."""
    return not getattr(env, "symmetric_about_axis", True)


def believed_socket_x(env: InsertionEnv, axis: np.ndarray, yaw_error: float) -> np.ndarray | None:
    """The believed x axis of a keyed socket (the true one turned by ``yaw_error`` about the
    believed ``axis``), or None for a round one (the plug keeps its start orientation)."""
    if not is_keyed(env):
        return None
    _, frame = env.socket_frame()
    x = frame[:, 0] - axis * (frame[:, 0] @ axis)
    x /= np.linalg.norm(x)
    return np.cos(yaw_error) * x + np.sin(yaw_error) * np.cross(axis, x)


#: The turn compliance (rad per N m, per step) of a demonstrator that cannot see the tilt: with
#: it the tilt-blind peg demonstrator inserted on all 24 episodes on sockets tilted +-0.04 and
#: +-0.05 rad (3 reset seeds, pans +-0.15; ``examples/jam_probe.py --demonstrators``), against
#: 20 at 0.2, 5 holding the plug as it came down, and 19 for the demonstrator that sees the tilt.
TILT_BLIND_TURN_COMPLIANCE = 0.5


def tilt_blind_kwargs(turn_compliance: float = TILT_BLIND_TURN_COMPLIANCE) -> dict[str, Any]:
    """:class:`ScriptedInserter`'s arguments for a demonstrator that cannot see the tilt (as
    a dataset's collection stats record them under ``inserter``)."""
    return {"sees_tilt": False, "turn_compliance": float(turn_compliance)}


#: Per-task defaults of :class:`ScriptedInserter` (by env class name), over the constructor's.
#: The clip needs a firmer push than the peg, in the descent as in the insertion: its barbs
#: must bend the prongs to ride over the lips (the privileged controller's 5 mm lead at gain 4,
#: 20 mm/s, is what snaps it in; here the servo gain is 2, so a 10 mm lead and a 20 mm/s cap).
#: Pushed as gently as the peg, prongs that went straight into their holes stall on the lips,
#: which the descent takes for the socket face, and the search then drags them about.
#: Approach speeds pace both demonstrators like the paper's human (about 6 s to insert, 8 s
#: episodes), so that a learned policy has room to be faster than its teacher: the clip needs
#: no search and would otherwise insert in under 4 s.
TASK_DEFAULTS: dict[str, dict[str, float]] = {
    "ClipInsertEnv": {
        "approach_speed": 0.012,
        "insert_lead": 0.010,
        "insert_speed": 0.02,
        "descend_speed": 0.02,
    },
}


class ScriptedInserter:
    """Positive demonstrator (see the module docstring). Call :meth:`reset` after
    ``env.reset``, then call it with each observation for the action.

    Args:
        env: the unwrapped insertion env.
        rng: draws the belief error (and the spiral's start angle).
        noise: the belief error model.
        approach_height: waypoint above the believed opening (m).
        approach_speed: tip speed while approaching (m/s).
        descend_speed: tip speed while lowering onto the socket (m/s).
        search_speed: speed along the search spiral (m/s).
        spiral_pitch: radial growth of the spiral per turn (m); under the ~2.5 mm width of
            lateral offsets from which the chamfered plug drops into the hole.
        press_depth: while searching the target is this far (m) below the surface the tip
            rests on: a light push, yielded to by the admittance layer.
        drop_depth: a tip this far (m) below that surface has caught the hole's edge with its
            chamfer: the spiral stops and the push down, laterally compliant, centres it.
        below_belief: descending this far (m) below the believed opening without touching
            anything means the plug is going into the hole.
        centring_compliance: lateral give (m per N of contact force) while not yet seated.
        seated_depth: below the surface by this much (m) the bore guides the plug alone.
        insert_speed: tip speed while inserting (m/s).
        max_centring_step: cap (m) on that give per step.
        patience: steps after a catch with no progress before it is taken for a false one.
        insert_lead: during the insertion the target runs this far (m) ahead of the tip.
        contact_motion: a tip moving less than this (m) per step along the axis while
            commanded down is taken to be resting on something.
        sees_tilt: False: the belief takes the socket as level (its axis straight up, as
            at tilt 0, whatever the pan), not as tilted (the belief's axis error still applies).
        turn_compliance: during the insertion the plug is turned about the contact moment
            it feels at the tip by this much per step (rad per N m); 0: it is held.
        max_turn_step: cap on that turn per step (rad).

    Parameters left at None take the task's value from :data:`TASK_DEFAULTS` (keyed by the env
    class), else the peg's (``_TUNED``). For a part that is not round (the clip) the believed
    socket frame also has a turn about the axis, the true one plus ``noise.yaw_std``, and the
    plug is turned with it.
    """

    name = "insert"

    def __init__(
        self,
        env: InsertionEnv,
        rng: np.random.Generator | None = None,
        noise: PoseNoise | None = None,
        approach_height: float = 0.006,
        approach_speed: float | None = None,
        descend_speed: float | None = None,
        search_speed: float = 0.01,
        spiral_pitch: float = 0.0018,
        press_depth: float | None = None,
        drop_depth: float | None = None,
        insert_lead: float | None = None,
        contact_motion: float | None = None,
        below_belief: float | None = None,
        centring_compliance: float | None = None,
        seated_depth: float | None = None,
        insert_speed: float | None = None,
        max_centring_step: float | None = None,
        patience: int | None = None,
        sees_tilt: bool = True,
        turn_compliance: float = 0.0,
        max_turn_step: float = 0.01,
    ):
        if not (turn_compliance >= 0 and max_turn_step >= 0):
            raise ValueError(
                f"turn_compliance and max_turn_step must be >= 0, got {turn_compliance} and "
                f"{max_turn_step}"
            )
        given = {k: v for k, v in locals().items() if k in _TUNED and v is not None}
        params = {**_TUNED, **TASK_DEFAULTS.get(type(env).__name__, {}), **given}
        approach_speed, descend_speed = params["approach_speed"], params["descend_speed"]
        press_depth, drop_depth = params["press_depth"], params["drop_depth"]
        insert_lead, contact_motion = params["insert_lead"], params["contact_motion"]
        below_belief, centring_compliance = params["below_belief"], params["centring_compliance"]
        seated_depth, insert_speed = params["seated_depth"], params["insert_speed"]
        max_centring_step, patience = params["max_centring_step"], int(params["patience"])
        self.env = env
        self.rng = rng if rng is not None else np.random.default_rng()
        self.noise = noise if noise is not None else PoseNoise()
        self.teleop = CartesianTeleop.for_env(env)
        self.approach_height, self.approach_speed = approach_height, approach_speed
        self.descend_speed, self.search_speed = descend_speed, search_speed
        self.spiral_pitch, self.press_depth = spiral_pitch, press_depth
        self.drop_depth, self.insert_lead = drop_depth, insert_lead
        self.contact_motion = contact_motion
        self.below_belief = below_belief
        self.centring_compliance = centring_compliance
        self.seated_depth, self.insert_speed = seated_depth, insert_speed
        self.max_centring_step, self.patience = max_centring_step, patience
        self.sees_tilt = bool(sees_tilt)
        self.turn_compliance, self.max_turn_step = float(turn_compliance), float(max_turn_step)
        self._caught_steps = 0
        self.phase = "approach"

    def reset(self) -> None:
        """Draw this episode's belief of the socket pose (call after ``env.reset``)."""
        position_error, axis_error = self.noise.sample(self.rng)
        self.position_error, self.axis_error = position_error, axis_error
        self.centre, axis = believed_socket(self.env, position_error, axis_error)
        if not self.sees_tilt:  # level: the axis at tilt 0, perturbed as the belief's is
            up = np.array([axis_error[0], axis_error[1], 1.0])
            axis = up / np.linalg.norm(up)
        self.yaw_error = (
            float(self.rng.normal(0.0, self.noise.yaw_std)) if is_keyed(self.env) else 0.0
        )
        socket_x = believed_socket_x(self.env, axis, self.yaw_error)
        self.basis = socket_basis(axis, socket_x)
        self.orientation = aligned_orientation(axis, socket_x)
        self.phase = "approach"
        self._last_height: float | None = None
        self._surface = 0.0
        self._anchor = np.zeros(2)
        self._heights: list[float] = []
        self._last_target = np.zeros(3)
        self._wiggle_angle = 0.0
        self._angle = float(self.rng.uniform(0.0, 2.0 * np.pi))
        self._arc = 0.0

    # geometry in the believed socket frame --------------------------------------------------

    def _local(self, point: np.ndarray) -> np.ndarray:
        return self.basis.T @ (point - self.centre)

    def _world(self, local: np.ndarray) -> np.ndarray:
        return self.centre + self.basis @ local

    def _servo(self, local_target: np.ndarray, speed: float) -> np.ndarray:
        tip, flange = self.env.plug_tip()
        twist = pose_twist(
            tip, flange, self._world(local_target), self.orientation, max_speed=speed
        )
        return self.teleop(twist)

    # policy ---------------------------------------------------------------------------------

    def __call__(self, observation=None) -> np.ndarray:
        tip, _ = self.env.plug_tip()
        local = self._local(tip)
        height = float(local[2])
        moved = None if self._last_height is None else self._last_height - height
        self._last_height = height

        if self.phase == "approach":
            target = np.array([0.0, 0.0, self.approach_height])
            if np.linalg.norm(local - target) < 0.001:
                self.phase = "descend"
            else:
                return self._servo(target, self.approach_speed)
        if self.phase == "descend":
            if height < -self.below_belief:  # went straight in: the bore guides it
                self.phase = "insert"
                self._caught_steps = 0
                self._surface = height + self.seated_depth
            elif moved is not None and moved < self.contact_motion and height < 0.003:
                self._surface = height
                self._last_target = local.copy()
                self.phase = "search"
            else:
                target = np.array([0.0, 0.0, height - self.insert_lead])
                return self._servo(target, self.descend_speed)
        if self.phase == "search":
            # The surface the tip rests on: the highest of the last few heights, so that
            # settling after the touch-down is not mistaken for a drop into the hole.
            recent = self._heights[-3:]
            self._heights.append(height)
            caught = len(recent) >= 2 and height < max(recent) - self.drop_depth
            if not caught:
                self._surface = max(recent) if recent else height
                return self._servo(self._spiral_target(), self.search_speed)
            self._surface = max(recent)
            self._caught_steps = 0
            self.phase = "insert"
        if self._is_false_catch(height):
            self.phase = "search"
            self._heights = []
            return self._servo(self._spiral_target(), self.search_speed)
        return self._insert(local, _joint_torque(observation))

    def _is_false_catch(self, height: float) -> bool:
        """Still on the surface ``patience`` steps after a catch: it was not the hole (the
        plug bounced or tilted); go on searching."""
        if height < self._surface - self.seated_depth:
            return False
        self._caught_steps += 1
        return self._caught_steps > self.patience and height > self._surface - 2 * self.drop_depth

    def _insert(self, local: np.ndarray, torque: np.ndarray | None) -> np.ndarray:
        """Push down the axis, following the bore laterally. Until the plug is seated its
        chamfer may rest on the rim, where a straight push stalls: then, as a person feels
        which way the plug is pushed and gives way, the tip moves along the lateral contact
        force (estimated from the joint torques through the Jacobian), which on the rim points
        to the centre of the hole."""
        height = float(local[2])
        lateral = local[:2].copy()
        centring = height > self._surface - self.seated_depth
        if torque is None or not (centring or self.turn_compliance):
            wrench = None
        else:  # one least-squares solve for both the centring and the turn
            wrench = self._contact_wrench(torque)
        if wrench is not None and centring:
            shift = self.centring_compliance * (self.basis.T @ wrench[:3])[:2]
            norm = np.linalg.norm(shift)
            if norm > self.max_centring_step:
                shift *= self.max_centring_step / norm
            lateral += shift
        if wrench is not None and self.turn_compliance:
            self._give_way_to_the_twist(wrench[3:])
        target = np.array([lateral[0], lateral[1], height - self.insert_lead])
        return self._servo(target, self.insert_speed)

    def _give_way_to_the_twist(self, moment: np.ndarray) -> None:
        """Turn the held orientation about the contact ``moment`` at the tip (N m): a plug
        leaning in the bore is pressed by the wall at its tip on one side and at the rim on the
        other, and that moment turns it towards the hole's axis."""
        size = float(np.linalg.norm(moment))
        angle = min(self.turn_compliance * size, self.max_turn_step)
        if angle > 0:
            self.orientation = axis_angle_rotation(moment / size, angle) @ self.orientation

    def _contact_wrench(self, torque: np.ndarray) -> np.ndarray:
        """Force (N) and moment about the tip (N m), world frame, that the surroundings exert
        on the plug: tau = J^T w for the wrench w the arm exerts, so it is -pinv(J^T) tau."""
        q = self.env.data.qpos[self.env.arm_qpos_adr]
        jac = self.teleop.kinematics.jacobian(q)
        return -np.linalg.lstsq(jac.T, torque, rcond=1e-3)[0]

    def _spiral_target(self) -> np.ndarray:
        """Next point of the spiral r = pitch * turns, advanced by one step's arc length."""
        self._arc += self.search_speed * self.env.dt
        # Arc length of r = b * phi is ~ b * phi^2 / 2, so phi = sqrt(2 s / b), b = pitch / 2 pi.
        b = self.spiral_pitch / (2.0 * np.pi)
        phi = np.sqrt(2.0 * self._arc / b)
        radius = b * phi
        angle = self._angle + phi
        depth = self._surface - self.press_depth
        self._last_target = np.array([radius * np.cos(angle), radius * np.sin(angle), depth])
        return self._last_target


#: The constructor's defaults of the tuned parameters (the peg's), before ``TASK_DEFAULTS``.
_TUNED: dict[str, float] = {
    "approach_speed": 0.018,
    "descend_speed": 0.01,
    "press_depth": 0.002,
    "drop_depth": 0.0004,
    "insert_lead": 0.006,
    "contact_motion": 0.0003,
    "below_belief": 0.004,
    "centring_compliance": 0.002,
    "seated_depth": 0.0025,
    "insert_speed": 0.015,
    "max_centring_step": 0.0004,
    "patience": 3,
}


def _joint_torque(observation) -> np.ndarray | None:
    """The gravity-compensated joint torques of an observation (state[14:21]), if any."""
    if observation is None:
        return None
    state = observation["state"] if isinstance(observation, dict) else observation
    return np.asarray(state[14:21], dtype=float)
