"""Build and compile the MuJoCo model of the robot a ``RobotParams`` names.

``build_xml`` hands the parameters to the robot's own builder (``RobotSpec.build_xml_fn``,
e.g. ``robot/bioloid_a/build.py``); ``build_model`` compiles the result, cached per
parameter set. ``meshes=True`` adds the visual-only Bioloid meshes of ``robot/meshes.py``
(the renderers' model): same bodies, joints, masses, inertias and collision geoms, so the
same physics, bit for bit (``tests/robot/test_meshes.py``).
"""

from __future__ import annotations

import functools

import mujoco

from evogait.robot.meshes import dress, dressed_xml_model, enabled
from evogait.robot.params import RobotParams


def build_xml(params: RobotParams | None = None, meshes: bool = False) -> str:
    """MJCF text of the robot ``params.name`` (default: the Type A) on a flat floor;
    ``meshes``: with the visual meshes (the mesh data inline)."""
    p = params or RobotParams()
    xml = p.spec.build_xml_fn(p)
    if not meshes:
        return xml
    return dress(mujoco.MjSpec.from_string(xml), p.spec).to_xml()


@functools.lru_cache(maxsize=16)
def build_model(params: RobotParams | None = None, meshes: bool = False) -> mujoco.MjModel:
    """Compile the robot model (cached per parameter set; treat the result as read-only).

    Args:
      params: the robot; None = the default Type A.
      meshes: add the visual-only Bioloid meshes (for rendering; the physics is the same).
    """
    p = params or RobotParams()
    if not meshes:
        return mujoco.MjModel.from_xml_string(build_xml(p))
    return dressed_xml_model(build_xml(p), p.spec)


def render_model(params: RobotParams | None = None) -> mujoco.MjModel:
    """The model the renderers draw: with the meshes unless ``EVOGAIT_MESHES=0``."""
    # The same cache entry as the physics' plain ``build_model(params)`` when off.
    return build_model(params, meshes=True) if enabled() else build_model(params)
