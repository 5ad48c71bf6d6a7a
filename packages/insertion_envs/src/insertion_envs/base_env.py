"""Base class of the insertion tasks: Panda arm, admittance layer, pan-tilt socket, wrist camera,
safety termination. Peg and clip tasks are small subclasses that fill in the hooks marked
``# methods to override``.
"""

from __future__ import annotations

import dataclasses
from functools import cache
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle

from insertion_envs.admittance import DEFAULT_COMPLIANCE, RATE_HZ, admittance_velocity
from insertion_envs.kinematics import solve_ik
from insertion_envs.rendering import CameraRenderer
from insertion_envs.robot import (
    ARM_JOINTS,
    END_EFFECTOR_SITE,
    SCENE_CAMERA_GROUPS,
    WRIST_CAMERA_GROUPS,
)
from insertion_envs.scene import SOCKET_OPENING, PanTilt, SceneConfig, build_model

MAX_JOINT_VELOCITY = 0.1  # rad/s, the paper's action bound
CONTROL_DT = 0.2  # s, the agent acts at 5 Hz
#: Plug tip at the start: this far above the nominal socket opening, plug axis vertical.
START_HEIGHT = 0.05
#: A tip this far (m) below the socket's face outside its footprint has gone down past the
#: socket's edge (inside the footprint only the hole lets it below the face): a safety stop.
BELOW_FACE_MARGIN = 0.003
#: Orientation of the flange at the start (columns: its axes in the world): pointing down.
START_ORIENTATION = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
#: A configuration in the elbow-up family from which the start pose is solved.
IK_SEED = np.array([-0.29, -0.16, 0.28, -2.19, 0.05, 0.46, -0.82])
UNSTABLE_JOINT_SPEED = 5.0  # rad/s; the servo never commands more than ~0.1


class InsertionEnv(gym.Env, EzPickle):
    """Shared machinery of the insertion tasks (see the subclasses for the task descriptions).

    Subclasses implement the hooks under ``# methods to override``.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 5}
    #: Scene layout of the task (its ``timestep`` is replaced by the constructor argument).
    scene = SceneConfig()
    #: Whether the held part fits its socket at any rotation about the insertion axis (a round
    #: peg); if not (the clip), controllers turn it with the socket's x axis.
    symmetric_about_axis = True

    def __init__(
        self,
        pan_range: tuple[float, float] = (-0.2, 0.2),
        tilt_range: tuple[float, float] = (-0.05, 0.05),
        compliance: float = DEFAULT_COMPLIANCE,
        joint_noise: float = 0.005,
        use_camera: bool = True,
        image_size: int = 128,
        workspace_half_extent: tuple[float, float, float] = (0.08, 0.08, 0.10),
        max_tilt: float = 0.35,
        terminate_on_success: bool = True,
        timestep: float = 0.001,
        render_mode: str | None = None,
        render_width: int = 640,
        render_height: int = 480,
    ):
        EzPickle.__init__(
            self, pan_range, tilt_range, compliance, joint_noise, use_camera, image_size,
            workspace_half_extent, max_tilt, terminate_on_success, timestep, render_mode,
            render_width, render_height,
        )  # fmt: skip
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, "
                f"got {render_mode!r}"
            )
        for name, (lo, hi) in (("pan_range", pan_range), ("tilt_range", tilt_range)):
            if not lo <= hi:
                raise ValueError(f"{name} must be (low, high) with low <= high, got {(lo, hi)}")
        if compliance < 0:
            raise ValueError(f"compliance must be >= 0, got {compliance}")
        ticks = 1.0 / (RATE_HZ * timestep) if timestep > 0 else 0.0
        if ticks < 1 or abs(ticks - round(ticks)) > 1e-6:
            # the admittance layer ticks at RATE_HZ on a whole number of physics steps
            raise ValueError(
                f"timestep must divide the {1000 / RATE_HZ:g} ms admittance tick into a whole "
                f"number of physics steps, got {timestep!r}"
            )
        shape = np.shape(workspace_half_extent)
        if shape != (3,):
            raise ValueError(f"workspace_half_extent must be (x, y, z) half-widths, got {shape}")
        for name, size in (
            ("render_width", render_width), ("render_height", render_height),
            ("image_size", image_size),
        ):  # fmt: skip
            if int(size) != size or size < 1:
                raise ValueError(f"{name} must be a positive integer, got {size!r}")
        self.pan_range = tuple(float(x) for x in pan_range)
        self.tilt_range = tuple(float(x) for x in tilt_range)
        self.compliance = float(compliance)
        self.joint_noise = float(joint_noise)
        self.use_camera = bool(use_camera)
        self.image_size = int(image_size)
        self.workspace_half_extent = np.asarray(workspace_half_extent, dtype=float)
        self.max_tilt = float(max_tilt)
        self.terminate_on_success = bool(terminate_on_success)
        self.render_mode = render_mode

        width, height = self.scene.offscreen_size
        offscreen = (max(width, render_width, image_size), max(height, render_height, image_size))
        self.scene_config = dataclasses.replace(
            self.scene, timestep=timestep, offscreen_size=offscreen
        )
        self.model = _compiled_model(type(self), self.scene_config)
        self.data = mujoco.MjData(self.model)
        self.pan_tilt: PanTilt = self.scene_config.pan_tilt
        self._ticks_per_step = round(CONTROL_DT * RATE_HZ)
        self._physics_per_tick = round(1.0 / (RATE_HZ * timestep))
        self.dt = CONTROL_DT

        m = self.model
        joint_ids = [m.joint(name).id for name in ARM_JOINTS]
        self._qpos_adr = m.jnt_qposadr[joint_ids]
        self._dof_adr = m.jnt_dofadr[joint_ids]
        self._ee_site = m.site(END_EFFECTOR_SITE).id
        self._tip_site = m.site("plug_tip").id
        self._mocap = m.body("socket").mocapid[0]
        # Touch sensors on the held part: its body's zone, and one per moving sub-part (a touch
        # sensor sees only its own body's contacts); the step's contact force is their sum.
        self._touch = np.array(
            [m.sensor_adr[i] for i in range(m.nsensor) if m.sensor(i).name.startswith("plug_touch")]
        )
        self.home_qpos = _home_configuration(type(self), self.scene_config)

        self.action_space = spaces.Box(-MAX_JOINT_VELOCITY, MAX_JOINT_VELOCITY, (7,), np.float32)
        obs_spaces = {"state": spaces.Box(-np.inf, np.inf, (24,), np.float64)}
        if self.use_camera:
            size = (self.image_size, self.image_size, 3)
            obs_spaces["image"] = spaces.Box(0, 255, size, np.uint8)
        self.observation_space = spaces.Dict(obs_spaces)

        self.socket_pose = {"pan": 0.0, "tilt": 0.0}
        self._camera_renderer: CameraRenderer | None = None
        self._scene_renderer: CameraRenderer | None = None  # render_mode="rgb_array"
        self._viewer = None  # render_mode="human": MuJoCo's window
        self._render_size = (render_width, render_height)
        self._needs_reset = True
        self._last_obs: dict[str, np.ndarray] | None = None

    # methods to override ----------------------------------------------------------------------

    @classmethod
    def _add_plug(cls, spec: mujoco.MjSpec, body: mujoco.MjsBody) -> None:
        """Fill the held part's body (frame on the flange axis, z outwards); add the sites
        ``plug_tip`` and ``plug_touch_zone`` (see ``plugs.py``)."""
        raise NotImplementedError

    @classmethod
    def _add_socket(cls, body: mujoco.MjsBody) -> None:
        """Add the socket's geoms to ``body``, whose frame is the opening (z out of it)."""
        raise NotImplementedError

    def _insertion_state(self) -> dict[str, Any]:
        """Ground truth of the insertion: at least ``is_success`` and ``insertion_depth``."""
        raise NotImplementedError

    #: Half extents (m) of the socket's face along the opening frame's x and y: its footprint
    #: (set by each task, for the ``beside_socket`` safety stop).
    socket_face_half_extent: tuple[float, float]

    # Gymnasium API ----------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = options or {}
        pose = options.get("socket_pose")
        if pose is None:
            pan = self.np_random.uniform(*self.pan_range)
            tilt = self.np_random.uniform(*self.tilt_range)
        else:
            try:
                pan, tilt = float(pose["pan"]), float(pose["tilt"])
            except (KeyError, TypeError, ValueError):
                raise ValueError(
                    f"options['socket_pose'] must be {{'pan': rad, 'tilt': rad}}, got {pose!r}"
                ) from None
            if not np.isfinite([pan, tilt]).all():
                raise ValueError(f"options['socket_pose'] must be finite, got {pose!r}")
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        self.set_socket_pose(pan, tilt)
        noise = self.np_random.uniform(-self.joint_noise, self.joint_noise, size=7)
        d.qpos[self._qpos_adr] = self.home_qpos + noise
        d.act[:] = d.qpos[self._qpos_adr]  # servo set-points start where the joints are
        mujoco.mj_forward(m, d)
        self._needs_reset = False
        self._max_torque = 0.0
        self._max_force = 0.0
        obs = self._get_obs()
        self._last_obs = obs
        info = self._get_info(terminated_by=None)
        if self.render_mode == "human":
            self.render()
        return obs, info

    def step(self, action):
        if self._needs_reset:
            raise gym.error.ResetNeeded("Call reset() before step() (and after an episode ends).")
        action = self._validate_action(action)
        m, d = self.model, self.data
        self._max_torque = 0.0
        self._max_force = 0.0
        unstable = False
        for _ in range(self._ticks_per_step):
            torque = self.joint_torque()
            d.ctrl[:] = admittance_velocity(action, torque, self.compliance)
            mujoco.mj_step(m, d, self._physics_per_tick)
            self._max_torque = max(self._max_torque, float(np.abs(self.joint_torque()).max()))
            self._max_force = max(self._max_force, float(d.sensordata[self._touch].sum()))
            if self._is_unstable():
                unstable = True
                break

        if unstable:
            terminated_by = "unstable"
            obs = self._last_obs
        else:
            obs = self._get_obs()
            terminated_by = self._termination_reason()
        info = self._get_info(terminated_by)
        terminated = terminated_by is not None
        reward = 1.0 if info["is_success"] and terminated_by in ("success", None) else 0.0
        self._needs_reset = terminated
        self._last_obs = obs
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, False, info

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode to the env.")
            return None
        width, height = self._render_size
        if self.render_mode == "rgb_array":
            # Our own renderer, as the wrist camera's: it draws in its own GL context, so envs
            # side by side (and this env's wrist camera) never draw into each other's buffers.
            if self._scene_renderer is None:
                self._scene_renderer = CameraRenderer(
                    self.model, "scene", width, height, SCENE_CAMERA_GROUPS
                )
            return self._scene_renderer.render(self.data)
        if self._viewer is None:
            from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer

            self._viewer = MujocoRenderer(
                self.model, self.data, camera_name="scene", width=width, height=height
            )
        # Draw the detailed arm, not the wrist camera's low-poly hand.
        viewer = self._viewer._get_viewer(self.render_mode)
        viewer.vopt.geomgroup[:] = [int(g in SCENE_CAMERA_GROUPS) for g in range(6)]
        return self._viewer.render(self.render_mode)

    def close(self):
        for renderer in (self._camera_renderer, self._scene_renderer):
            if renderer is not None:
                renderer.close()
        self._camera_renderer = self._scene_renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

    # public helpers ---------------------------------------------------------------------------

    def set_socket_pose(self, pan: float, tilt: float) -> None:
        """Move the pan-tilt unit (rad). Called at reset; may also be called mid-episode."""
        position, quat = self.pan_tilt.opening_pose(pan, tilt)
        self.data.mocap_pos[self._mocap] = position
        self.data.mocap_quat[self._mocap] = quat
        self.socket_pose = {"pan": float(pan), "tilt": float(tilt)}
        mujoco.mj_kinematics(self.model, self.data)

    def socket_frame(self) -> tuple[np.ndarray, np.ndarray]:
        """Position of the socket opening and its 3x3 orientation (z = out of the socket)."""
        quat = self.data.mocap_quat[self._mocap]
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, quat)
        return self.data.mocap_pos[self._mocap].copy(), mat.reshape(3, 3)

    def plug_tip(self) -> tuple[np.ndarray, np.ndarray]:
        """Position of the plug tip and the flange orientation (z = along the plug, outwards)."""
        d = self.data
        return d.site_xpos[self._tip_site].copy(), d.site_xmat[self._tip_site].reshape(3, 3).copy()

    def tip_in_socket_frame(self) -> np.ndarray:
        """The plug tip in the socket frame (m): x and y across the hole's axis (+x: the wrist
        camera's side at reset), z above the opening's plane (negative once in)."""
        opening, frame = self.socket_frame()
        return frame.T @ (self.plug_tip()[0] - opening)

    def plug_axis_in_socket_frame(self) -> np.ndarray:
        """The plug's axis (from the flange towards its tip) in the socket frame: (0, 0, -1)
        when it is square to the hole; its x and y are then about how far (rad) it leans
        across the hole's axis, +x towards the wrist camera's side at reset."""
        _, frame = self.socket_frame()
        return frame.T @ self.plug_tip()[1][:, 2]

    @property
    def arm_dofs(self) -> np.ndarray:
        """Indices of the seven arm joints in ``qvel`` (and Jacobian columns)."""
        return self._dof_adr

    @property
    def tip_site(self) -> int:
        """MuJoCo id of the plug-tip site."""
        return self._tip_site

    @property
    def arm_qpos_adr(self) -> np.ndarray:
        return self._qpos_adr

    # internals --------------------------------------------------------------------------------

    def _validate_action(self, action) -> np.ndarray:
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (7,):
            raise ValueError(f"action must have shape (7,) (joint velocities), got {action.shape}")
        if not np.all(np.isfinite(action)):
            raise ValueError(f"action contains NaN or inf: {action}")
        # Out-of-range velocities are clipped to the action bounds, as the arm's limits would.
        return np.clip(action, -MAX_JOINT_VELOCITY, MAX_JOINT_VELOCITY)

    def joint_torque(self) -> np.ndarray:
        """Gravity-compensated joint torque: what the joints exert against contact (and limits).
        Gravity is compensated exactly, so this is the constraint torque with its sign flipped
        (a torque sensor reads the effort that holds the arm against the obstacle)."""
        return -self.data.qfrc_constraint[self._dof_adr]

    def _is_unstable(self) -> bool:
        d = self.data
        qvel = d.qvel[self._dof_adr]
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            return True
        if np.abs(qvel).max() > UNSTABLE_JOINT_SPEED:
            return True
        return d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0

    def _termination_reason(self) -> str | None:
        if self._insertion_state()["is_success"] and self.terminate_on_success:
            return "success"
        tip, flange = self.plug_tip()
        if np.any(np.abs(tip - SOCKET_OPENING) > self.workspace_half_extent):
            return "workspace"
        if _angle_from_down(flange[:, 2]) > self.max_tilt:
            return "orientation"
        if self._beside_socket():
            return "beside_socket"
        return None

    def _beside_socket(self) -> bool:
        """Tip below the socket's face outside its footprint: lowered past the socket's edge,
        where a real cell has fixtures and where the wrist image looks like an insertion."""
        local = self.tip_in_socket_frame()
        half_x, half_y = self.socket_face_half_extent
        outside = abs(local[0]) > half_x or abs(local[1]) > half_y
        return bool(outside and local[2] < -BELOW_FACE_MARGIN)

    def _get_obs(self) -> dict[str, np.ndarray]:
        d = self.data
        state = np.concatenate(
            [
                d.qpos[self._qpos_adr],
                d.qvel[self._dof_adr],
                self.joint_torque(),
                d.site_xpos[self._ee_site],
            ]
        )
        obs = {"state": state}
        if self.use_camera:
            obs["image"] = self._render_wrist()
        return obs

    def _render_wrist(self) -> np.ndarray:
        if self._camera_renderer is None:
            size = self.image_size
            self._camera_renderer = CameraRenderer(
                self.model, "wrist", size, size, WRIST_CAMERA_GROUPS
            )
        return self._camera_renderer.render(self.data)

    def _get_info(self, terminated_by: str | None) -> dict[str, Any]:
        insertion = self._insertion_state()
        opening, _ = self.socket_frame()
        return {
            "is_success": bool(insertion["is_success"]),
            "terminated_by": terminated_by,
            "socket_pose": {**self.socket_pose, "position": opening},
            "max_joint_torque": self._max_torque,
            "max_contact_force": self._max_force,
            **{k: v for k, v in insertion.items() if k != "is_success"},
        }


def _angle_from_down(axis: np.ndarray) -> float:
    return float(np.arccos(np.clip(-axis[2], -1.0, 1.0)))


@cache
def _compiled_model(env_class: type[InsertionEnv], config: SceneConfig) -> mujoco.MjModel:
    """Compiled once per task and configuration; envs share it (it is never modified)."""
    return build_model(env_class._add_plug, env_class._add_socket, config)


@cache
def _home_configuration(env_class: type[InsertionEnv], config: SceneConfig) -> np.ndarray:
    """Arm joints with the plug tip ``START_HEIGHT`` above the nominal opening, plug vertical."""
    model = _compiled_model(env_class, config)
    data = mujoco.MjData(model)
    joint_ids = [model.joint(name).id for name in ARM_JOINTS]
    qpos_adr, dofs = model.jnt_qposadr[joint_ids], model.jnt_dofadr[joint_ids]
    data.qpos[qpos_adr] = IK_SEED
    target = SOCKET_OPENING + np.array([0.0, 0.0, START_HEIGHT])
    site = model.site("plug_tip").id
    qpos, error = solve_ik(model, data, site, qpos_adr, dofs, target, START_ORIENTATION)
    if error > 1e-5:
        raise RuntimeError(f"could not solve the start pose (error {error:.2e})")
    return qpos
