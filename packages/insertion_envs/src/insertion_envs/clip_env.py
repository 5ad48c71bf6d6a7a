"""Clip insertion: a clip with two compliant, barbed prongs snapped into two square holes."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from insertion_envs.base_env import InsertionEnv
from insertion_envs.clip_parts import PRONG_SIDES, Clip, ClipHousing, add_clip, add_clip_housing
from insertion_envs.scene import SceneConfig, WristCamera

CLIP = Clip()
HOUSING = ClipHousing()
#: A barb counts as caught when its catch corner is at least this far (m) below the lip's
#: underside and overlaps the lip by at least this much: it has snapped back under the ledge.
CATCH_MARGIN = 0.0002


class ClipInsertEnv(InsertionEnv):
    """
    ## Description
    A Franka Panda holds a plastic clip about 5 cm above a housing on a pan-tilt unit. The clip
    has two prongs, 28 mm apart, each 18 mm long with a barb at its tip; the housing has two
    square holes whose outer edge carries a lip. Pushed in, each barb rides over its lip, which
    bends the prong inwards, and snaps out under the lip (the catch). Both prongs must be seated.
    The prongs bend on passive compliant hinges that no encoder reads, so the state of the clip
    cannot be inferred from the arm's joints; the housing turns with the pan (up to 0.2 rad)
    and the clip must be turned to match. This is the clip task of Vecerik et al. (2019), "A
    Practical Approach to Insertion with Variable Socket Position Using Deep Reinforcement
    Learning".

    ## Action Space
    ``Box(-0.1, 0.1, (7,), float32)``: joint velocities (rad/s) of the seven arm joints, held
    for 0.2 s (5 Hz). Values outside the bounds are clipped; an action of the wrong shape or
    with NaN/inf raises ``ValueError``. The velocities go through a 100 Hz admittance layer,
    ``v = v_a - sigma * tau`` (``compliance`` = sigma), into a joint-velocity servo.

    ## Observation Space
    ``Dict``, as in the peg task:
    - ``"state"``: ``Box(-inf, inf, (24,), float64)``: joint positions (7, rad), joint
      velocities (7, rad/s), gravity-compensated joint torques (7, N m), end-effector
      position (3, m, world frame). The prongs' flexion is not in it.
    - ``"image"``: ``Box(0, 255, (128, 128, 3), uint8)``: RGB from the wrist camera, which sees
      the prongs and the housing (absent with ``use_camera=False``).

    ## Rewards
    Sparse: 1.0 on the step that seats both prongs (ground truth), else 0.0.

    ## Starting State
    Joints at a pose with the point between the prong tips 5 cm above the nominal housing
    opening and the clip vertical, plus uniform noise of +-``joint_noise`` rad per joint;
    prongs straight. Housing pan and tilt uniform in ``pan_range`` and ``tilt_range`` (or
    ``options={"socket_pose": {"pan": p, "tilt": t}}``).

    ## Episode End
    - Termination on success: both barbs past their lips and caught under them
      (``info["terminated_by"] == "success"``).
    - Termination for safety, as in the peg task: the point between the prong tips leaves the
      workspace box (``"workspace"``), the clip tilts more than ``max_tilt`` from vertical
      (``"orientation"``), that point goes more than 3 mm below the housing's face outside the
      housing (``"beside_socket"``), or the physics becomes unstable (``"unstable"``).
    - Truncation after 40 steps (8 s), by the ``TimeLimit`` of the registered ids.

    ``info`` holds ``is_success``, ``inserted`` (both prongs seated), ``prongs_seated``
    (``(left, right)``), ``prong_left_seated``, ``prong_right_seated``, ``prong_left_depth``
    and ``prong_right_depth`` (m, each prong tip below the opening), ``prong_left_flex`` and
    ``prong_right_flex`` (rad, positive = bent inwards; diagnostics, never observed),
    ``terminated_by``, ``socket_pose`` (``pan``, ``tilt``, ``position`` of the housing's
    frame: midway between the openings), ``insertion_depth`` (m, the point between the prong
    tips below the opening), ``radial_offset`` (m, that point from the housing's axis),
    ``max_joint_torque`` (N m) and ``max_contact_force`` (N, on the clip and its prongs).

    ## Arguments
    As the peg task: ``gym.make("ClipInsertRandom-v0", compliance=0.05, joint_noise=0.005,
    use_camera=True, image_size=128, pan_range=(-0.2, 0.2), tilt_range=(-0.05, 0.05),
    workspace_half_extent=(0.08, 0.08, 0.10), max_tilt=0.35, terminate_on_success=True,
    timestep=0.001, render_mode=None)``. ``Fixed``: pan = tilt = 0; ``LessRandom``: pan
    +-0.1, tilt +-0.05; ``Random``: pan +-0.2, tilt +-0.05 (rad).

    ## Version History
    - v0: initial release.
    """

    #: The clip is held further out than the peg (its tip 1 cm beyond), and the wrist camera
    #: sits a little further out and back, so that the prongs show below the fingers, which
    #: would hide them in the peg's layout.
    scene = SceneConfig(
        plug_mount=0.24, camera=WristCamera(position=(0.09, 0.0, 0.17), look_at=0.36)
    )
    symmetric_about_axis = False
    socket_face_half_extent = (HOUSING.half_width, HOUSING.half_length)

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        m = self.model
        self._catch_sites = {n: m.site(f"prong_{n}_catch").id for n in PRONG_SIDES}
        self._prong_tips = {n: m.site(f"prong_{n}_tip").id for n in PRONG_SIDES}
        self._flex_adr = {n: m.jnt_qposadr[m.joint(f"prong_{n}_flex").id] for n in PRONG_SIDES}

    @classmethod
    def _add_plug(cls, spec: mujoco.MjSpec, body: mujoco.MjsBody) -> None:
        add_clip(spec, body, CLIP)

    @classmethod
    def _add_socket(cls, body: mujoco.MjsBody) -> None:
        add_clip_housing(body, HOUSING)

    def barb_catch(self, name: str) -> tuple[float, float, float]:
        """Where one prong's barb catch corner is in its own hole (m): across the hole (the
        housing's x), outwards from the hole's centre towards its lip, and height above the
        opening (negative inside)."""
        opening, frame = self.socket_frame()
        x, y, z = frame.T @ (self.data.site_xpos[self._catch_sites[name]] - opening)
        return float(x), float(PRONG_SIDES[name] * y - HOUSING.half_spacing), float(z)

    def prong_seated(self, name: str) -> bool:
        """Ground truth for one prong: its barb's catch corner under the lip of its own hole,
        below the lip's underside and reaching out over the lip's edge, not past the floor."""
        x, outward, z = self.barb_catch(name)
        return bool(
            -z >= HOUSING.lip_thickness + CATCH_MARGIN
            and -z <= HOUSING.depth
            and abs(x) <= HOUSING.half_x
            and outward >= HOUSING.outer_edge + CATCH_MARGIN
            and outward <= HOUSING.pocket
        )

    def prong_tip(self, name: str) -> np.ndarray:
        """One prong's tip in the housing's frame (m; z above the opening, negative inside)."""
        opening, frame = self.socket_frame()
        return frame.T @ (self.data.site_xpos[self._prong_tips[name]] - opening)

    def roll(self) -> float:
        """The clip's roll about the housing's x axis (rad; + puts the right prong lower), from
        the depths of the two prong tips (a prong's flexion hardly moves its tip's depth)."""
        lower = (self.prong_tip("left")[2] - self.prong_tip("right")[2]) / (
            2.0 * HOUSING.half_spacing
        )
        return float(np.arcsin(np.clip(lower, -1.0, 1.0)))

    def yaw(self) -> float:
        """The clip's yaw about the housing's z axis (rad; + turns it anticlockwise seen from
        above the opening), from the prong tips' places across the holes (flexion bends a
        prong along the prong line, not across it). The holes leave 0.7 mm either side of a
        prong 14 mm off the axis: about 0.05 rad of yaw."""
        along = PRONG_SIDES["left"] * (self.prong_tip("left") - self.prong_tip("right"))
        return float(np.arctan2(-along[0], along[1]))

    def prong_flex(self, name: str) -> float:
        """Flexion of one prong (rad, positive = bent inwards, towards the other prong)."""
        # The prong on the housing's +y side sits on the flange's -y: inwards is +y there, a
        # negative rotation about the hinge's x axis.
        return float(-PRONG_SIDES[name] * self.data.qpos[self._flex_adr[name]])

    def _insertion_state(self) -> dict[str, Any]:
        opening, frame = self.socket_frame()
        tip, _ = self.plug_tip()
        local = frame.T @ (tip - opening)
        seated = tuple(self.prong_seated(n) for n in PRONG_SIDES)
        state: dict[str, Any] = {
            "is_success": all(seated),
            "inserted": all(seated),
            "prongs_seated": seated,
            "insertion_depth": float(-local[2]),
            "radial_offset": float(np.hypot(local[0], local[1])),
        }
        for name, is_seated in zip(PRONG_SIDES, seated, strict=True):
            state[f"prong_{name}_seated"] = is_seated
            state[f"prong_{name}_depth"] = float(-self.prong_tip(name)[2])
            state[f"prong_{name}_flex"] = self.prong_flex(name)
        return state
