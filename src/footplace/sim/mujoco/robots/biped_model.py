"""The biped's MJCF, written from a :class:`BipedSpec`, and the index layout of the compiled model.

Two variants share one writer:

* ``planar``: the torso has three root joints, slide x, slide z and a pitch
  hinge (axis y), so it moves in the sagittal plane only but can pitch (the
  stance hip must hold it upright, as in 3D). Each leg has a hip pitch hinge
  and the prismatic knee; no hip roll.
* ``3d``: a free root joint; each leg has a hip roll hinge (axis x), a hip
  pitch hinge (axis y) and the prismatic knee. The feet use condim 4
  (torsional friction), which holds the yaw the hips have no joint for.

Only the feet collide with the floor among the leg geoms' partners; robot
links do not collide with each other. Every actuated joint carries two
actuators: a servo (MuJoCo ``general``, force = kp (u − q) − kd q̇, its
damping integrated implicitly by ``implicitfast``) and a ``motor`` for the
feed-forward force; the controller sets u, the feed-forward and, at each
support exchange, the servo gains per simulation (stance or swing).

Sensors (all position or velocity stage, so current after ``mj_step1``
except ``touch``, which reads the contact forces of the last step):
``com`` = ``subtree_com`` of the torso, the root body (the whole-body COM),
``com_vel`` its linear velocity (MuJoCo's ``mj_subtreeVel``), ``angmom`` the
angular momentum about it, hip and foot
site positions and velocities, and a touch sensor around each foot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from footplace.errors import ConfigError
from footplace.sim.mujoco._lazy import require_mujoco
from footplace.sim.mujoco.robots.base import SIDES
from footplace.sim.mujoco.spec import BipedSpec

__all__ = ["BipedModel", "biped_mjcf", "compile_biped", "SIDES", "VARIANTS"]


VARIANTS = ("planar", "3d")

_HINGE_ARMATURE = 0.02  # reflected rotor inertia of the hip actuators [kg·m²]
_SLIDE_ARMATURE = 0.05  # reflected mass of the knee actuator [kg]
_JOINT_DAMPING = 0.2  # passive joint damping [N·m·s/rad], [N·s/m]


def _joints(variant: str) -> tuple[str, ...]:
    return ("hip_roll", "hip_pitch", "knee") if variant == "3d" else ("hip_pitch", "knee")


def _variant(variant: str) -> str:
    if variant not in VARIANTS:
        raise ConfigError("walker.variant", variant, f"must be one of {', '.join(VARIANTS)}")
    return variant


def _f(x: float) -> str:
    return f"{x:.9g}"


def biped_mjcf(spec: BipedSpec, variant: str = "planar") -> str:
    """The MJCF text of the biped, standing with its hips ``leg_length`` above the foot centres.

    Args:
        spec: body, contact and gain parameters (validated already).
        variant: ``"planar"`` or ``"3d"``.

    Returns:
        an MJCF string, compiled by :func:`compile_biped`.
    """
    variant = _variant(variant)
    s = spec
    r = s.foot_radius
    hip_z = s.leg_length + r
    condim = 4 if variant == "3d" else 3
    if variant == "3d":
        root = '      <freejoint name="root"/>\n'
    else:
        root = (
            '      <joint name="root_x" type="slide" axis="1 0 0"/>\n'
            '      <joint name="root_z" type="slide" axis="0 0 1"/>\n'
            '      <joint name="root_pitch" type="hinge" axis="0 1 0"/>\n'
        )
    legs = []
    for side, sign in zip(SIDES, (1.0, -1.0), strict=True):
        y = sign * s.hip_width / 2
        roll = (
            f'        <joint name="hip_roll_{side}" type="hinge" axis="1 0 0" range="-0.6 0.6"'
            f' armature="{_HINGE_ARMATURE}" damping="{_JOINT_DAMPING}"/>\n'
            if variant == "3d"
            else ""
        )
        shank_top = s.leg_length - s.shank_length
        legs.append(
            f'      <site name="hip_{side}" pos="0 {_f(y)} 0" size="0.01"/>\n'
            f'      <body name="thigh_{side}" pos="0 {_f(y)} 0">\n'
            f"{roll}"
            f'        <joint name="hip_pitch_{side}" type="hinge" axis="0 1 0" range="-1.2 1.2"'
            f' armature="{_HINGE_ARMATURE}" damping="{_JOINT_DAMPING}"/>\n'
            f'        <geom name="thigh_{side}" type="capsule" fromto="0 0 0 0 0 {_f(-s.thigh_length)}"'
            f' size="0.035" mass="{_f(s.thigh_mass)}"/>\n'
            f'        <body name="shank_{side}">\n'
            f'          <joint name="knee_{side}" type="slide" axis="0 0 -1"'
            f' range="{_f(s.knee_min)} {_f(s.knee_max)}" armature="{_SLIDE_ARMATURE}"'
            f' damping="{_JOINT_DAMPING}"/>\n'
            f'          <geom name="shank_{side}" type="capsule"'
            f' fromto="0 0 {_f(-shank_top)} 0 0 {_f(-(s.leg_length - r))}" size="0.02"'
            f' mass="{_f(s.shank_mass)}"/>\n'
            f'          <geom name="foot_{side}" type="sphere" pos="0 0 {_f(-s.leg_length)}" size="{_f(r)}"'
            f' mass="{_f(s.foot_mass)}" contype="2" conaffinity="1" condim="{condim}"'
            f' friction="{_f(s.friction)} {_f(s.torsional_friction)} 0.0001"/>\n'
            f'          <site name="foot_{side}" pos="0 0 {_f(-s.leg_length)}" size="{_f(1.2 * r)}"/>\n'
            f"        </body>\n"
            f"      </body>\n"
        )
    actuators, motors = [], []
    for side in SIDES:
        for joint in _joints(variant):
            kp, kd = (
                (s.swing_knee_kp, s.swing_knee_kd) if joint == "knee" else (s.swing_hip_kp, s.swing_hip_kd)
            )
            actuators.append(
                f'    <general name="servo_{joint}_{side}" joint="{joint}_{side}" gainprm="{_f(kp)}"'
                f' biastype="affine" biasprm="0 {_f(-kp)} {_f(-kd)}"/>\n'
            )
            motors.append(f'    <motor name="ff_{joint}_{side}" joint="{joint}_{side}"/>\n')
    sensors = [
        '    <subtreecom name="com" body="torso"/>\n',
        '    <subtreelinvel name="com_vel" body="torso"/>\n',
        '    <subtreeangmom name="angmom" body="torso"/>\n',
    ]
    for kind in ("hip", "foot"):
        for side in SIDES:
            sensors.append(
                f'    <framepos name="{kind}_pos_{side}" objtype="site" objname="{kind}_{side}"/>\n'
            )
            sensors.append(
                f'    <framelinvel name="{kind}_vel_{side}" objtype="site" objname="{kind}_{side}"/>\n'
            )
    for side in SIDES:
        sensors.append(f'    <touch name="touch_{side}" site="foot_{side}"/>\n')
    half = (s.torso_depth / 2, s.torso_width / 2, s.torso_height / 2)
    return (
        f'<mujoco model="footplace_biped_{variant}">\n'
        '  <compiler angle="radian" autolimits="true"/>\n'
        f'  <option timestep="{_f(s.timestep)}" integrator="implicitfast" gravity="0 0 {_f(-s.gravity)}"/>\n'
        '  <default><geom contype="2" conaffinity="0" condim="3"/></default>\n'
        "  <asset>\n"  # visual only: a checker floor and a light for rendering
        '    <texture name="grid" type="2d" builtin="checker" rgb1=".25 .3 .35" rgb2=".4 .45 .5"'
        ' width="256" height="256" mark="edge" markrgb=".15 .15 .15"/>\n'
        '    <material name="grid" texture="grid" texrepeat="2 2" texuniform="true"/>\n'
        "  </asset>\n"
        "  <worldbody>\n"
        '    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true"/>\n'
        f'    <geom name="floor" type="plane" size="0 0 0.05" contype="1" conaffinity="1" material="grid"'
        f' friction="{_f(s.friction)} {_f(s.torsional_friction)} 0.0001"/>\n'
        f'    <body name="torso" pos="0 0 {_f(hip_z)}">\n'
        f"{root}"
        f'      <geom name="torso" type="box" size="{" ".join(_f(h) for h in half)}"'
        f' pos="0 0 {_f(s.torso_com_above_hip)}" mass="{_f(s.torso_mass)}" conaffinity="1"'
        ' rgba=".25 .45 .8 1"/>\n'
        f"{''.join(legs)}"
        "    </body>\n"
        "  </worldbody>\n"
        f"  <actuator>\n{''.join(actuators)}{''.join(motors)}  </actuator>\n"
        f"  <sensor>\n{''.join(sensors)}  </sensor>\n"
        "</mujoco>\n"
    )


@dataclass(frozen=True)
class BipedModel:
    """A compiled biped and where its quantities live in MuJoCo's arrays.

    Attributes:
        spec: the parameters it was written from.
        variant: ``"planar"`` or ``"3d"``.
        model: the ``mujoco.MjModel``.
        xml: the MJCF text.
        joints: actuated joint names per leg, e.g. ``("hip_pitch", "knee")``.
        qpos_leg, qvel_leg: ``(2, j)`` qpos / qvel addresses of each leg's joints.
        servo, motor: ``(2, j)`` actuator ids (servo u, feed-forward).
        sensor: ``{name: slice}`` into ``sensordata``.
        root_nq, root_nv: size of the root joints' qpos / qvel.
    """

    spec: BipedSpec
    variant: str
    model: object
    xml: str
    joints: tuple[str, ...]
    qpos_leg: np.ndarray
    qvel_leg: np.ndarray
    servo: np.ndarray
    motor: np.ndarray
    sensor: dict
    root_nq: int
    root_nv: int

    @property
    def nu(self) -> int:
        """Actuators [–]."""
        return int(self.model.nu)


def compile_biped(spec: BipedSpec | None = None, variant: str = "planar") -> BipedModel:
    """Write and compile the biped; the spec is validated before MuJoCo sees it.

    Raises:
        ConfigError: a bad variant, or ``walker.backend='mujoco'`` without mujoco.
    """
    spec = BipedSpec() if spec is None else spec
    if not isinstance(spec, BipedSpec):
        raise ConfigError("walker.biped", type(spec).__name__, "must be a BipedSpec")
    variant = _variant(variant)
    mujoco = require_mujoco()
    xml = biped_mjcf(spec, variant)
    model = mujoco.MjModel.from_xml_string(xml)
    joints = _joints(variant)
    qpos_leg = np.array([[model.joint(f"{j}_{s}").qposadr[0] for j in joints] for s in SIDES])
    qvel_leg = np.array([[model.joint(f"{j}_{s}").dofadr[0] for j in joints] for s in SIDES])
    servo = np.array([[model.actuator(f"servo_{j}_{s}").id for j in joints] for s in SIDES])
    motor = np.array([[model.actuator(f"ff_{j}_{s}").id for j in joints] for s in SIDES])
    sensor = {}
    for i in range(model.nsensor):
        sens = model.sensor(i)
        sensor[sens.name] = slice(int(sens.adr[0]), int(sens.adr[0] + sens.dim[0]))
    root_nq, root_nv = (7, 6) if variant == "3d" else (3, 3)
    return BipedModel(
        spec, variant, model, xml, joints, qpos_leg, qvel_leg, servo, motor, sensor, root_nq, root_nv
    )
