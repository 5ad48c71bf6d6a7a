"""The clip (a held part with two compliant prongs) and its housing (two square holes with a
catch), for the clip task.

Why compliant joints, not MuJoCo flex (not tried here): a flex body (a soft mesh) would need
many small elements to bend like a prong, each one more body in the stiff-contact solve (solref
0.002 at a 1 ms timestep), and a coarse one would not keep the barb's sharp catch edge. Here
each prong is a rigid body on a hinge at its root with a spring, damping and a little armature
(added inertia, so that a 0.3 g prong does not ring at the timestep), which bends it as a
cantilever does at its tip, and its barb stays an exact convex shape. The hinges are passive:
no actuator, no encoder (the env reads only the seven arm joints), so the flexion is hidden
from the agent as on the real clip.

Frames. Clip: the held body's frame on the flange axis, z outwards; the two prongs side by side
along its y axis, their barbs facing outwards (away from the clip's centre). Housing: the
mount's frame at the midpoint between the two openings, z out of the housing, the holes along
its y axis. With the flange aligned to the housing (``controllers.aligned_orientation``) the
flange's y is the housing's -y: the prong on the flange's -y side goes into the hole on the
housing's +y side; both are called ``left`` (the robot's left at zero pan).

Snap fit. A hole is square across (x) and longer than the prong inwards (room to flex); at the
opening a lip overhangs its outer side. Going in, a barb's slope rides the lip's edge and
bends the prong inwards; past the lip the prong springs back and the barb's flat top (the
catch) sits under the lip's underside: it is seated and cannot be pulled straight out. On
the floor a ramp at the foot of the inner wall pushes a tip that lands beside its rest position
back out, so a clip pressed to the floor keeps both barbs under their lips.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from insertion_envs.plugs import add_plug_geom, add_touch_zone
from insertion_envs.robot import GROUP_SHARED
from insertion_envs.sockets import HOUSING_RGBA, SOCKET_RGBA, add_fixture_geom

CLIP_RGBA = (0.2, 0.45, 0.85, 1.0)
PRONG_RGBA = (0.3, 0.6, 0.95, 1.0)
#: Prongs by name and the side (sign of the housing's y) of their hole.
PRONG_SIDES = {"left": 1.0, "right": -1.0}
#: Plastic on plastic (an acetal clip in an ABS housing): lower than the steel peg's 0.5. With
#: 0.5 the barb's slope and the hole's side walls hold the prong by friction before it bends.
CLIP_FRICTION = (0.25, 0.005, 0.0001)


@dataclass(frozen=True)
class Clip:
    """Dimensions in metres, stiffness in N m/rad."""

    half_spacing: float = 0.014  # prong axes +-14 mm from the clip's axis
    stem_half: float = 0.004  # square stem held between the fingers
    stem_length: float = 0.058  # from the held body's frame to the bridge
    stem_above: float = 0.02  # and on beyond the frame, between the fingers
    bridge_thickness: float = 0.006
    prong_length: float = 0.018  # hinge to tip
    prong_width: float = 0.003  # along the prong line (the direction it bends in)
    prong_depth: float = 0.004  # across
    barb: float = 0.001  # how far the barb's catch stands out of the prong's outer face
    barb_height: float = 0.0025  # catch face above the tip
    tip_inset: float = 0.0006  # chamfer at the tip: the slope starts this far in
    stiffness: float = 0.05
    damping: float = 0.002
    armature: float = 2e-6
    flex_limit: float = 0.25  # rad, hinge range either way

    @property
    def hinge_z(self) -> float:
        return self.stem_length + self.bridge_thickness

    @property
    def tip_z(self) -> float:
        return self.hinge_z + self.prong_length


@dataclass(frozen=True)
class ClipHousing:
    """Two square holes (centres at y = +-``half_spacing``) in a block, dimensions in metres."""

    half_spacing: float = 0.014
    half_x: float = 0.0027  # 4 mm prong: 0.7 mm clearance on each side
    outer_edge: float = 0.0018  # lip edge from the hole's centre (prong face 1.5 mm: 0.3 mm)
    inner_wall: float = 0.0035  # inner wall from the hole's centre: 2 mm room to bend in
    pocket: float = 0.003  # outer wall under the lip (relaxed barb at 2.5 mm: 0.5 mm)
    lip_thickness: float = 0.002
    depth: float = 0.010  # hole floor below the opening
    ramp_height: float = 0.003  # floor ramp on the hole's inner side, up to the inner wall
    ramp_foot: float = 0.0012  # its foot on the floor: 0.3 mm in from a prong tip (0.9 mm)
    half_width: float = 0.02  # block half-extent across the holes (x)
    half_length: float = 0.03  # block half-extent along the holes (y)
    base_depth: float = 0.045  # solid block under the holes, down to the pan-tilt bracket


def _prism(name: str, spec: mujoco.MjSpec, vertices: np.ndarray) -> str:
    spec.add_mesh(name=name, uservert=np.asarray(vertices, dtype=float).flatten().tolist())
    return name


def _prong_tip_vertices(clip: Clip, outward: float) -> np.ndarray:
    """The prong's last ``barb_height`` (prong frame: z from the hinge, y outwards times
    ``outward``): a convex piece with a chamfered tip, the barb's slope on the outer side and
    the barb's flat top (the catch) at ``barb_height`` above the tip."""
    w, hx, b, h, c = (
        clip.prong_width / 2,
        clip.prong_depth / 2,
        clip.barb,
        clip.barb_height,
        clip.tip_inset,
    )
    z_tip, z_top = clip.prong_length, clip.prong_length - h
    slope = (w + b - (w - c)) / h  # outward per metre up from the tip
    points = []
    for x in (-hx, hx):
        points += [(x, -w, z_top), (x, w + b, z_top)]  # top: prong section plus the catch
        points += [(x, -w, z_tip - c), (x, w - c + slope * c, z_tip - c)]
    for x in (-(hx - c), hx - c):
        points += [(x, -w + c, z_tip), (x, w - c, z_tip)]
    vertices = np.array(points)
    vertices[:, 1] *= outward
    return vertices


def _clip_geom(body: mujoco.MjsBody, **attributes) -> mujoco.MjsGeom:
    """A geom of the clip: a held part's geom (``add_plug_geom``) with plastic friction."""
    geom = add_plug_geom(body, **attributes)
    geom.friction = CLIP_FRICTION
    return geom


def add_clip(spec: mujoco.MjSpec, body: mujoco.MjsBody, clip: Clip) -> None:
    """Stem and bridge on the held body, one hinged body per prong, and the sites the env
    reads: ``plug_tip`` between the prong tips, ``prong_<side>_catch`` at each barb's outer
    catch corner, touch zones on the clip and on each prong."""
    _clip_geom(
        body,
        name="clip_stem",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[clip.stem_half, clip.stem_half, (clip.stem_length + clip.stem_above) / 2],
        pos=[0.0, 0.0, (clip.stem_length - clip.stem_above) / 2],
        rgba=CLIP_RGBA,
        mass=0.01,
    )
    span = clip.half_spacing + clip.prong_width / 2 + clip.barb
    _clip_geom(
        body,
        name="clip_bridge",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[clip.prong_depth / 2 + 0.001, span, clip.bridge_thickness / 2],
        pos=[0.0, 0.0, clip.stem_length + clip.bridge_thickness / 2],
        rgba=CLIP_RGBA,
        mass=0.005,
    )
    body.add_site(name="plug_tip", pos=[0.0, 0.0, clip.tip_z], size=[0.0015, 0, 0])
    add_touch_zone(
        body,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[clip.prong_depth, span + 0.002, clip.hinge_z / 2 + 0.002],
        pos=[0.0, 0.0, clip.hinge_z / 2],
    )
    body_length = clip.prong_length - clip.barb_height
    for name, side in PRONG_SIDES.items():
        outward = -side  # the flange's y is the housing's -y
        prong = body.add_body(
            name=f"prong_{name}", pos=[0.0, outward * clip.half_spacing, clip.hinge_z]
        )
        prong.gravcomp = 1.0
        prong.add_joint(
            name=f"prong_{name}_flex",
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=[1.0, 0.0, 0.0],
            stiffness=[clip.stiffness, 0.0, 0.0],
            damping=[clip.damping, 0.0, 0.0],
            armature=clip.armature,
            range=[-clip.flex_limit, clip.flex_limit],
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        )
        _clip_geom(
            prong,
            name=f"prong_{name}_shaft",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[clip.prong_depth / 2, clip.prong_width / 2, body_length / 2],
            pos=[0.0, 0.0, body_length / 2],
            rgba=PRONG_RGBA,
            mass=0.0003,
        )
        mesh = _prism(f"prong_{name}_barb", spec, _prong_tip_vertices(clip, outward))
        _clip_geom(
            prong,
            name=f"prong_{name}_barb",
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname=mesh,
            rgba=PRONG_RGBA,
            mass=0.0001,
        )
        catch = [0.0, outward * (clip.prong_width / 2 + clip.barb), body_length]
        prong.add_site(name=f"prong_{name}_catch", pos=catch, size=[0.0008, 0, 0])
        prong.add_site(name=f"prong_{name}_tip", pos=[0, 0, clip.prong_length], size=[0.0008, 0, 0])
        zone = prong.add_site(
            name=f"prong_{name}_touch_zone",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[clip.prong_depth, clip.prong_width + clip.barb, clip.prong_length / 2 + 0.002],
            pos=[0.0, 0.0, clip.prong_length / 2],
            rgba=[0, 0, 0, 0],
        )
        zone.group = 5
        # Summed with the clip body's own sensor by the env (sensors named ``plug_touch*``).
        touch = spec.add_sensor(name=f"plug_touch_prong_{name}", type=mujoco.mjtSensor.mjSENS_TOUCH)
        touch.objtype = mujoco.mjtObj.mjOBJ_SITE
        touch.objname = f"prong_{name}_touch_zone"


def _housing_geom(body: mujoco.MjsBody, **attributes) -> mujoco.MjsGeom:
    """A geom of the housing: a fixture geom (``add_fixture_geom``) with plastic friction."""
    geom = add_fixture_geom(body, **attributes)
    geom.friction = CLIP_FRICTION
    return geom


def _box(body: mujoco.MjsBody, name: str, lo, hi, rgba=SOCKET_RGBA) -> None:
    """An axis-aligned fixture box between two corners (mount frame)."""
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    _housing_geom(
        body,
        name=name,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=(hi - lo) / 2,
        pos=(hi + lo) / 2,
        rgba=rgba,
    )


def _add_floor_ramp(body: mujoco.MjsBody, name: str, side: float, housing: ClipHousing) -> None:
    """A slope at the foot of a hole's inner wall, from ``ramp_foot`` inside the hole's centre
    on the floor up to ``ramp_height`` on the inner wall: a prong tip pressed onto the floor
    beside its rest position is pushed back outwards, under its lip. Without it the soft
    prongs let the clip float ~0.8 mm along the prong line on the floor, one barb off its lip.
    A box tilted about x whose top face is the slope; the rest of it lies inside the block."""
    h = housing
    run, rise = h.inner_wall - h.ramp_foot, h.ramp_height
    length = float(np.hypot(run, rise))
    # slope's normal, out of the block into the hole (housing y, z): outwards and up
    normal = np.array([side * rise, run]) / length
    foot = np.array([side * (h.half_spacing - h.ramp_foot), -h.depth])
    top = np.array([side * (h.half_spacing - h.inner_wall), -h.depth + rise])
    half_thickness = 0.002
    centre = (foot + top) / 2 - half_thickness * normal
    angle = np.arctan2(-normal[0], normal[1])  # turns the box's z onto the normal
    _housing_geom(
        body,
        name=name,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[h.half_x, length / 2, half_thickness],
        pos=[0.0, centre[0], centre[1]],
        quat=[np.cos(angle / 2), np.sin(angle / 2), 0.0, 0.0],
        rgba=SOCKET_RGBA,
    )


def add_clip_housing(body: mujoco.MjsBody, housing: ClipHousing) -> None:
    """The block with its two holes, out of boxes (MuJoCo has no concave primitives): two side
    slabs across the holes' x extent, a strip between the holes, on each outer side a lip
    strip at the opening over a pocket strip set further out, and each hole's floor ramp."""
    h = housing
    c, hx, W, Y, D, t = (
        h.half_spacing,
        h.half_x,
        h.half_width,
        h.half_length,
        h.depth,
        h.lip_thickness,
    )
    for sx, name in ((1.0, "front"), (-1.0, "back")):
        lo, hi = sorted((sx * hx, sx * W))
        _box(body, f"housing_{name}", [lo, -Y, -D], [hi, Y, 0.0])
    _box(body, "housing_middle", [-hx, -(c - h.inner_wall), -D], [hx, c - h.inner_wall, 0.0])
    for name, side in PRONG_SIDES.items():
        for part, offset, z_lo, z_hi in (
            ("lip", h.outer_edge, -t, 0.0),
            ("pocket", h.pocket, -D, -t),
        ):
            lo, hi = sorted((side * (c + offset), side * Y))
            _box(body, f"hole_{name}_{part}", [-hx, lo, z_lo], [hx, hi, z_hi])
    if h.ramp_height > 0:
        for name, side in PRONG_SIDES.items():
            _add_floor_ramp(body, f"hole_{name}_ramp", side, h)
    _box(body, "housing_base", [-W, -Y, -h.base_depth], [W, Y, -D], rgba=HOUSING_RGBA)
    # Marks on the housing's face beside each hole: drawn only (they help to see the holes).
    for name, side in PRONG_SIDES.items():
        mark = body.add_geom(
            name=f"hole_{name}_mark",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.006, 0.0005, 0.0001],
            pos=[0.0, side * (c + 0.006), 0.0001],
            rgba=[0.95, 0.95, 0.9, 1.0],
            contype=0,
            conaffinity=0,
        )
        mark.group = GROUP_SHARED
