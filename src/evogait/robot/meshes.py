"""Visual-only meshes that make the Type A look like a Bioloid: AX-12A servos and frames.

The collision model (``robot/bioloid_a/build.py``) is boxes; this module dresses it for
the renderers with AX-12A cases (32 x 50 x 40 mm, rounded edges, the horn 11.5 mm from
the top end, horn disc and idler), U-brackets and side plates, chest plates, the CM-530
on the back, the head and rounded foot plates. All geometry is generated here from
published outer dimensions (no third-party CAD file is shipped; ``docs/meshes.md`` says
why): each part is the convex hull of points that MuJoCo computes at compile time.

Every added geom is visual only: ``contype=0 conaffinity=0`` (it never collides), group
``VISUAL_GROUP`` (drawn by default), and the robot's compiler has
``inertiafromgeom="false"`` with an explicit ``<inertial>`` on every body, so no mass or
inertia changes. The box geoms move to group ``COLLISION_GROUP`` (hidden by default; the
interactive viewer shows them with key 3). ``tests/robot/test_meshes.py`` checks that
masses, inertias, ``evogait simulate --json`` and rollout states are bit-identical.

``EVOGAIT_MESHES=0`` in the environment turns the meshes off for the renderers.
"""

from __future__ import annotations

import os

import mujoco
import numpy as np

from evogait.robot.registry import default_robot

VISUAL_GROUP = 2
"""Geom group of the visual meshes (MuJoCo draws groups 0-2 by default)."""
COLLISION_GROUP = 3
"""Geom group the collision boxes move to in a dressed model (hidden by default)."""
ENV_VAR = "EVOGAIT_MESHES"
"""Set to 0 (or off, false, no) to render the plain boxes."""

SERVO_RGBA = (0.09, 0.09, 0.10, 1.0)
HORN_RGBA = (0.55, 0.56, 0.58, 1.0)
FRAME_RGBA = (0.80, 0.81, 0.83, 1.0)
DARK_RGBA = (0.22, 0.23, 0.25, 1.0)
ACCENT_RGBA = (0.12, 0.35, 0.75, 1.0)
LED_RGBA = (0.9, 0.15, 0.1, 1.0)

# AX-12A outer dimensions (e-Manual: 32 x 50 x 40 mm, W x H x D) and the horn's place.
AX_THICK = 0.032  # along the horn axis
AX_LONG = 0.050  # the long side
AX_DEPTH = 0.040
AX_HORN_FROM_END = 0.0115  # horn axis to the near end face
AX_HORN_OFFSET = AX_LONG / 2 - AX_HORN_FROM_END  # case centre to horn axis
HORN_R, HORN_T = 0.011, 0.0025
IDLER_R, IDLER_T = 0.007, 0.002
PLATE_T = 0.002  # bracket sheet thickness
EAR = AX_THICK / 2 + HORN_T + PLATE_T / 2  # bracket ear mid-plane from the servo's mid-plane


def enabled() -> bool:
    """Whether renderers should dress the robot (``EVOGAIT_MESHES``, default on)."""
    return os.environ.get(ENV_VAR, "1").strip().lower() not in ("0", "off", "false", "no")


# --- point clouds whose convex hull is the part (in the part's own frame) ----------------


def _circle(r: float, n: int) -> np.ndarray:
    a = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)


def _sphere(r: float) -> np.ndarray:
    pts = []
    for el in np.linspace(-np.pi / 2, np.pi / 2, 5):
        n = 1 if abs(abs(el) - np.pi / 2) < 1e-9 else 8
        for az in np.linspace(0, 2 * np.pi, n, endpoint=False):
            pts.append((np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)))
    return r * np.array(pts)


def rounded_box(size: tuple[float, float, float], r: float) -> np.ndarray:
    """Points of a box of full sides ``size`` with all edges rounded to radius ``r``."""
    half = np.asarray(size, float) / 2 - r
    signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
    return np.concatenate([c + _sphere(r) for c in signs * half])


def rounded_plate(sx: float, sy: float, t: float, r: float) -> np.ndarray:
    """Points of a plate (x by y, thickness ``t`` along z) with its corners rounded."""
    ring = _circle(r, 12)
    pts = []
    for cx in (-1, 1):
        for cy in (-1, 1):
            c = np.array([cx * (sx / 2 - r), cy * (sy / 2 - r)])
            for z in (-t / 2, t / 2):
                pts += [(*(c + p), z) for p in ring]
    return np.array(pts)


def link_plate(a: tuple[float, float], b: tuple[float, float], r: float, t: float) -> np.ndarray:
    """Points of a flat link (x-z plane, thickness ``t`` along y): round ends of radius ``r``
    about the points ``a`` and ``b`` (x, z), like a Bioloid bracket's side plate."""
    ring = _circle(r, 16)
    pts = []
    for cx, cz in (a, b):
        for y in (-t / 2, t / 2):
            pts += [(cx + p[0], y, cz + p[1]) for p in ring]
    return np.array(pts)


# --- placing parts ---------------------------------------------------------------------


def _quat(rot: np.ndarray) -> list[float]:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(rot, dtype=float).ravel())
    return q.tolist()


def _frame(axis, long) -> np.ndarray:  # noqa: ANN001
    """Rotation whose y is ``axis`` (the horn axis) and whose -z is ``long`` (from the horn
    towards the case centre)."""
    y = np.asarray(axis, float)
    z = -np.asarray(long, float)
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=1)


class _Dresser:
    """Adds meshes (by a key, once each) and visual geoms to an ``MjSpec``."""

    def __init__(self, spec: mujoco.MjSpec):
        self.spec = spec
        self.meshes: set[str] = set()
        self.count = 0

    def mesh(self, key: str, points: np.ndarray) -> str:
        name = f"vis_{key}"
        if name not in self.meshes:
            self.spec.add_mesh(name=name, uservert=np.asarray(points, float).ravel().tolist())
            self.meshes.add(name)
        return name

    def geom(self, body: str, rgba, pos=(0, 0, 0), rot=None, **kw) -> None:  # noqa: ANN001
        g = self.spec.body(body).add_geom(**kw)
        g.name = f"vis{self.count}_{body}"
        self.count += 1
        g.pos = [float(v) for v in pos]
        if rot is not None:
            g.quat = _quat(rot)
        g.rgba = list(rgba)
        g.contype, g.conaffinity, g.group = 0, 0, VISUAL_GROUP
        g.density, g.mass = 0.0, 0.0

    def part(self, body: str, key: str, points: np.ndarray, rgba, pos=(0, 0, 0), rot=None) -> None:  # noqa: ANN001
        name = self.mesh(key, points)
        self.geom(body, rgba, pos, rot, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=name)

    def disc(self, body: str, centre, axis, r: float, t: float, rgba) -> None:  # noqa: ANN001
        axis = np.asarray(axis, float)
        y = np.cross(axis, _other(axis))
        rot = _frame(y / np.linalg.norm(y), -axis)  # z along the axis
        self.geom(
            body,
            rgba,
            centre,
            rot,
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[r, t / 2, 0.0],
        )

    def servo(self, body: str, horn, axis, long, horn_side: float = 1.0) -> None:  # noqa: ANN001
        """An AX-12A whose horn axis passes through ``horn`` along ``axis``; its case
        extends from the horn along ``long``; the horn disc on the ``horn_side`` face
        (+1: +axis), the idler on the other."""
        horn, axis, long = (np.asarray(v, float) for v in (horn, axis, long))
        rot = _frame(axis, long)
        centre = horn + long * AX_HORN_OFFSET
        pts = rounded_box((AX_DEPTH, AX_THICK, AX_LONG), 0.003)
        self.part(body, "ax12a_case", pts, SERVO_RGBA, centre, rot)
        for side, r, t in ((horn_side, HORN_R, HORN_T), (-horn_side, IDLER_R, IDLER_T)):
            c = horn + axis * side * (AX_THICK / 2 + t / 2)
            self.disc(body, c, axis, r, t, HORN_RGBA if r == HORN_R else DARK_RGBA)

    def ear(self, body: str, a, b, r: float, y: float, key: str, plane: str = "xz") -> None:  # noqa: ANN001
        """A bracket side plate from ``a`` to ``b`` (2-D points in ``plane``) at offset ``y``
        along the plane's normal."""
        pts = link_plate(a, b, r, PLATE_T)
        rot, normal = _PLANES[plane]
        self.part(body, key, pts, FRAME_RGBA, np.asarray(normal, float) * y, rot)


# Rotation taking a link plate's own x-z plane to each body plane, and the plane's normal.
_PLANES = {
    "xz": (np.eye(3), (0, 1, 0)),
    "yz": (np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]], float), (1, 0, 0)),  # x -> y
    "xy": (np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], float), (0, 0, 1)),  # z -> y
}


def _other(axis: np.ndarray) -> np.ndarray:
    """A unit vector not parallel to ``axis``."""
    return np.array([1.0, 0, 0]) if abs(axis[0]) < 0.9 else np.array([0, 1.0, 0])


# --- the Type A ----------------------------------------------------------------------------


def _torso(d: _Dresser, torso: str) -> None:
    for s in (-1.0, 1.0):
        # Shoulder pitch servos (IDs 1/2): horns out at y = +-32 mm, cases hang down.
        d.servo(torso, (0, s * (0.032 - HORN_T - AX_THICK / 2), 0), (0, s, 0), (0, 0, -1))
        # Hip yaw servos (IDs 7/8): horns down at the hip yaw axes, cases towards the middle.
        horn = np.array([0, s * 0.0385, -0.0655 + HORN_T + AX_THICK / 2])
        d.servo(torso, horn, (0, 0, -1), (0, -s, 0))
    # Chest frames (front and back) and the CM-530 with its buttons on the back.
    plate = rounded_plate(0.064, 0.060, PLATE_T, 0.006)
    side = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], float)  # plate normal along x
    for x in (0.021, -0.021):
        d.part(torso, "chest_plate", plate, FRAME_RGBA, (x, 0, -0.012), side)
    d.part(torso, "belly", rounded_box((0.044, 0.064, 0.012), 0.003), FRAME_RGBA, (0, 0, -0.037))
    d.part(
        torso, "cm530", rounded_box((0.018, 0.060, 0.066), 0.004), DARK_RGBA, (-0.031, 0, -0.010)
    )
    for k, y in enumerate((-0.016, -0.008, 0.0, 0.008, 0.016)):
        rgba = LED_RGBA if k == 2 else FRAME_RGBA
        d.disc(torso, (-0.0405, y, 0.006), (1, 0, 0), 0.0025, 0.002, rgba)
    d.part(torso, "badge", rounded_box((0.003, 0.030, 0.020), 0.001), ACCENT_RGBA, (0.023, 0, 0))
    # Head: a rounded shell on a neck plate, with the sensor's two eyes.
    d.part(torso, "neck", rounded_box((0.026, 0.030, 0.008), 0.002), DARK_RGBA, (0, 0, 0.017))
    d.part(torso, "head", rounded_box((0.040, 0.052, 0.036), 0.010), FRAME_RGBA, (0, 0, 0.038))
    d.part(torso, "visor", rounded_box((0.004, 0.040, 0.014), 0.002), DARK_RGBA, (0.0195, 0, 0.04))
    for y in (-0.010, 0.010):
        d.disc(torso, (0.0215, y, 0.040), (1, 0, 0), 0.0035, 0.002, LED_RGBA)


def _arm(d: _Dresser, side: str) -> None:
    s = -1.0 if side == "r" else 1.0
    sh, up, fo = f"{side}_shoulder", f"{side}_upper_arm", f"{side}_forearm"
    # Shoulder bracket: a plate on the pitch horn, ears above and below the roll servo.
    d.part(sh, "sh_base", rounded_box((0.036, PLATE_T, 0.044), 0.001), FRAME_RGBA, (0.007, 0, 0))
    for z in (-EAR, EAR):
        d.ear(sh, (0.014, 0.044 * s), (0.0, 0.004 * s), 0.011, z, f"sh_ear{s:+.0f}", plane="xy")
    # Upper arm: the roll servo (ID 3/4) reaching out, a U-bracket to the elbow.
    d.servo(up, (0, 0, 0), (0, 0, 1), (0, s, 0))
    d.part(
        up, "ua_base", rounded_box((0.036, PLATE_T, 0.044), 0.001), FRAME_RGBA, (0, s * 0.040, 0)
    )
    for z in (-EAR, EAR):
        d.ear(up, (0, 0.0675 * s), (0, 0.041 * s), 0.011, z, f"ua_ear{s:+.0f}", plane="xy")
    # Forearm: the elbow servo (ID 5/6) and the hand's gripper bracket.
    d.servo(fo, (0, 0, 0), (0, 0, 1), (0, s, 0))
    d.part(fo, "wrist", rounded_box((0.034, 0.006, 0.030), 0.002), FRAME_RGBA, (0, s * 0.0415, 0))
    for x in (-0.010, 0.010):
        d.ear(fo, (0.044 * s, 0), (0.095 * s, 0), 0.006, x, f"finger{s:+.0f}", plane="yz")


def _leg(d: _Dresser, side: str, knee, ankle, fx: float) -> None:  # noqa: ANN001
    """``knee``: the shin body's (x, z) in the thigh's frame; ``ankle``: the ankle body's
    in the shin's; ``fx``: the sole's x offset."""
    s = -1.0 if side == "r" else 1.0
    yaw, th, sn, ft = f"{side}_hip_yaw", f"{side}_thigh", f"{side}_shin", f"{side}_foot"
    # Hip yaw bracket: a plate on the yaw horn, ears in front of and behind the hip block.
    d.part(
        yaw, "yaw_top", rounded_box((0.058, 0.036, PLATE_T), 0.002), FRAME_RGBA, (-0.013, 0, -0.001)
    )
    front, back = AX_HORN_FROM_END + PLATE_T / 2 + 0.001, -(AX_LONG - AX_HORN_FROM_END) - 0.002
    for x in (front, back):
        d.ear(yaw, (0, -0.001), (0, -0.05), 0.012, x, "yaw_ear", plane="yz")
    # Hip block (roll + pitch servos): drawn on the yaw bracket, its horns on the pitch axis.
    d.servo(yaw, (0, 0, -0.05), (0, s, 0), (-1, 0, 0))
    d.disc(yaw, (front - PLATE_T, 0, -0.05), (1, 0, 0), HORN_R, HORN_T, HORN_RGBA)
    # Thigh: two side plates from the hip pitch horns to the knee, with a web between.
    for y in (-EAR - PLATE_T, EAR + PLATE_T):
        d.ear(th, (0, 0), knee, 0.013, y, f"thigh_plate{knee[0]:.4f}_{knee[1]:.4f}")
    mid = (knee[0] / 2 - 0.004, 0, knee[1] / 2)
    d.part(th, "thigh_web", rounded_box((0.010, 2 * EAR, 0.030), 0.002), FRAME_RGBA, mid)
    # Shin: the knee servo (ID 13/14) hanging from the knee, plates down to the ankle.
    d.servo(sn, (0, 0, 0), (0, s, 0), (0, 0, -1))
    top = -(AX_LONG - AX_HORN_FROM_END) + 0.004
    for y in (-EAR, EAR):
        d.ear(sn, (0.0, top), ankle, 0.012, y, f"shin_plate{ankle[0]:.4f}_{ankle[1]:.4f}")
    d.part(
        sn, "shin_base", rounded_box((0.036, 2 * EAR, PLATE_T), 0.001), FRAME_RGBA,
        (0.002, 0, top - 0.004),
    )  # fmt: skip
    # Ankle block (pitch + roll servos): drawn on the foot, on its frame plate.
    d.servo(ft, (0, 0, 0), (0, s, 0), (-1, 0, 0))
    d.disc(ft, (AX_HORN_FROM_END + HORN_T / 2, 0, 0), (1, 0, 0), HORN_R, HORN_T, HORN_RGBA)
    d.part(
        ft, "ankle_frame", rounded_box((0.054, 0.034, 0.003), 0.001), FRAME_RGBA,
        (-AX_HORN_OFFSET, 0, -0.0215),
    )  # fmt: skip
    d.part(ft, "sole", rounded_plate(0.101, 0.061, 0.009, 0.010), FRAME_RGBA, (fx, 0, -0.0277))
    d.part(ft, "sole_pad", rounded_plate(0.093, 0.053, 0.002, 0.008), DARK_RGBA, (fx, 0, -0.0222))


def dress(spec: mujoco.MjSpec, robot=None) -> mujoco.MjSpec:  # noqa: ANN001
    """Add the visual meshes to the robot's ``MjSpec`` (in place) and hide the boxes.

    Args:
      spec: an ``MjSpec`` of a Type A build (``bioloid-a`` or ``bioloid-a-long``).
      robot: its ``RobotSpec``; None = the default robot's names.

    Returns:
      ``spec``.
    """
    robot = robot or default_robot()
    floor = robot.floor_geom
    for g in spec.geoms:
        if g.name != floor:
            g.group = COLLISION_GROUP
    d = _Dresser(spec)
    _torso(d, robot.torso_body)
    for side in ("r", "l"):
        _arm(d, side)
        shin_body, ankle_body = spec.body(f"{side}_shin"), spec.body(f"{side}_ankle")
        sole = spec.geom(robot.foot_geoms[0 if side == "r" else 1])
        knee = (float(shin_body.pos[0]), float(shin_body.pos[2]))
        ankle = (float(ankle_body.pos[0]), float(ankle_body.pos[2]))
        _leg(d, side, knee, ankle, fx=float(sole.pos[0]))
    return spec


def dressed_xml_model(xml: str, robot=None) -> mujoco.MjModel:  # noqa: ANN001
    """Compile ``xml`` (a Type A MJCF) with the visual meshes added."""
    return dress(mujoco.MjSpec.from_string(xml), robot).compile()


__all__ = [
    "COLLISION_GROUP",
    "ENV_VAR",
    "VISUAL_GROUP",
    "dress",
    "dressed_xml_model",
    "enabled",
    "link_plate",
    "rounded_box",
    "rounded_plate",
]
