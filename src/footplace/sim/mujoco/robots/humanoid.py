"""A spec-driven MJCF humanoid as a :class:`~footplace.sim.mujoco.robots.Robot`: whole-body control in numpy.

The model is the spec's MJCF (:class:`HumanoidSpec`) with what the backend
reads added through ``mujoco.MjSpec``: a sole site under each ankle (the
tracked foot point; its floor projection is the LIP pivot), a touch sensor
box around each sole, and the whole-body COM, COM velocity and angular
momentum sensors. Every actuator becomes a joint-space PD with feed-forward,
force = u − k_p q − k_d q̇ with u = k_p q* + k_d q̇* + τ_ff (MuJoCo integrates
the damping implicitly), the gains per simulation so that each leg switches
between stance and swing.

The controller, every update, vectorised over the n robots (legs found
from the spec's joint names; the chain from each foot up to the legs'
common ancestor, the "leg root", a pelvis), with J the world Jacobian of the
sole point over the leg's six hinges as if the leg root stood still,
J_j = [a_j × (s − o_j); a_j] (a_j, o_j the joint's axis and anchor):

* **Swing leg**: the sole follows the backend's target f(t) with the foot flat
  (its yaw the heading): one damped least-squares step
  Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ [f − s; e_R], q* = q + Δq, and the rate
  q̇* = Jᵀ (J Jᵀ + λ² I)⁻¹ [ḟ − v_r − ω_r × (s − x_r); −ω_r] relative to the
  leg root's motion (v_r, ω_r).
* **Stance leg**: the foot stays where it landed and the leg root goes
  upright, at the height that holds the COM at z_c: the wanted root pose
  (x_r + (z_c − h) ẑ, upright; h the COM's height above the stance sole,
  c_z − s_z from the legs' kinematics, by default, or the true c_z with
  ``gait.height_signal = "oracle"``) seen from the current root gives the foot a
  target in the root's frame, s* = x_r + R_r (s_0 − x_r*) (s_0: where the
  sole landed, at its current height s_z), and the same
  DLS step moves the leg to it; the rate moves the root at its horizontal
  velocity, not vertically, without turning.
* **Stance ankle** (``gait.ankle``): ``"passive"``, no stiffness and
  ``ankle_kd`` damping, so the centre of pressure stays under the ankle and
  the sole point is the LIP's pivot; or ``"stiff"`` (``stiff_ankle_kp``).
* **Feed-forward**: MuJoCo's bias forces (``qfrc_bias``: gravity and
  Coriolis), minus, on the stance leg, the weight carried through the sole:
  τ_ff = b − J_sᵀ F with F = M g (c − s) / (c_z − s_z), the LIP's ground
  force through the COM; clamped to the model's torque limits (and the
  spec's). The rest of the body (waist, arms, head) holds its start pose.

The start (:meth:`HumanoidRobot.reset`): the spec's start pose with bent
knees, the legs solved for flat feet ``step_width`` apart, set on the floor;
then ``settle_time`` in double support (stiff ankles, both feet carrying
the weight) lowering the COM to z_c, and ``shift_time`` moving it to its
initial offset over the left foot with its initial velocity. Then the right
foot lifts: step 0 begins.

Cost. At one robot a numpy call costs more than its arithmetic, so an update
reads the batch's fields with flat gathers (``ndarray.take``) whose indices
are fixed over a step (:class:`_LegIndex`: the legs stacked stance then swing
per robot) and writes its DLS right-hand sides into one array kept for the
run; the sums and products are the formulas' own, in their order (the
results are those of the written-out formulas to the last bit).
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from footplace.errors import ConfigError
from footplace.sim.mujoco._lazy import require_mujoco
from footplace.sim.mujoco._vec import YZX, ZXY, cross
from footplace.sim.mujoco.gait import min_jerk
from footplace.sim.mujoco.robots.base import SENSORS, SIDES, BatchViews, Robot
from footplace.sim.mujoco.robots.humanoid_spec import HumanoidSpec
from footplace.sim.mujoco.spec import GaitSpec

__all__ = ["HumanoidRobot", "compile_humanoid"]

_DLS = 1e-6  # damping λ² of the least-squares steps [m²]
_DAMPING = _DLS * np.eye(6)
_TOUCH_MARGIN = 0.006  # the touch box reaches this far beyond the sole's collision geoms [m]
_SOLE_MARGIN = 0.01  # the sole point lies at most this far outside the foot's collision geoms [m]
_RANGE_SLACK = 1e-3  # how far the start's solved leg joints may lie beyond their ranges [rad]
_MAX_SOLE_TURN = 30.0  # the sole frame's largest turn from level and forward in the model's qpos0 [deg]
_MAX_STIFFNESS = 4.0
"""The largest k_p dt²/I of a joint servo: ω dt ≤ 2 (ω = √(k_p/I)), beyond which an explicit step diverges."""
_MAX_DAMPING = 1e3
"""The largest k_d dt/I of a joint servo: a damping time I/k_d no shorter than a thousandth of a step."""
_GAIN_JOINTS = {
    "swing_kp": "leg joints",
    "swing_kd": "leg joints",
    "stance_kp": "hips, knees and joints without a servo",
    "stance_kd": "hips, knees and joints without a servo",
    "ankle_kd": "ankles",
    "stiff_ankle_kp": "ankles",
    "double_support_ankle_kp": "ankles",
    "double_support_ankle_kd": "ankles",
    "double_support_kd": "hips and knees",
}
"""The joints each gain of the spec drives (stance: the hips, the knees, and an upper body without servos)."""


_ROTATION_PLUS = np.array([7, 2, 3])  # M₂₁, M₀₂, M₁₀ of a flattened 3 × 3 M
_ROTATION_MINUS = np.array([5, 6, 1])  # M₁₂, M₂₀, M₀₁


def _rotation_error(r_des, r):
    """Small-angle rotation vector taking ``r`` to ``r_des`` in the world frame, vee(skew(R_d Rᵀ)).

    With M = R_d Rᵀ: ½ (M₂₁ − M₁₂, M₀₂ − M₂₀, M₁₀ − M₀₁). ``(..., 3, 3)`` each →
    ``(..., 3)``; exact in direction, sin θ in magnitude.
    """
    m = r_des @ np.swapaxes(r, -1, -2)
    flat = m.reshape(*m.shape[:-2], 9)
    return 0.5 * (flat.take(_ROTATION_PLUS, -1) - flat.take(_ROTATION_MINUS, -1))


def _dls(jac, error):
    """Damped least squares Jᵀ (J Jᵀ + λ² I)⁻¹ e for stacked ``(..., 6, 6)`` J and ``(..., k, 6)`` errors.

    Returns ``(..., k, 6)`` joint steps (one per error row set).
    """
    a = jac @ jac.swapaxes(-1, -2) + _DAMPING
    return error @ np.linalg.inv(a) @ jac  # A is symmetric: (A⁻¹ e)ᵀ = eᵀ A⁻¹


class _Layout:
    """Where the humanoid's pieces live in the compiled model (indices only)."""

    def __init__(self, model, spec: HumanoidSpec, feet, leg_root, base):
        self.feet = np.array(feet)  # (2,) foot body ids
        self.leg_root = leg_root
        self.base = base
        self.leg_joints = np.array(
            [[model.joint(j).id for j in spec.left_leg], [model.joint(j).id for j in spec.right_leg]]
        )  # (2, 6)
        self.leg_dofs = model.jnt_dofadr[self.leg_joints]
        self.leg_qpos = model.jnt_qposadr[self.leg_joints]
        joint_of = model.actuator_trnid[:, 0]
        act_of_joint = {int(j): a for a, j in enumerate(joint_of)}
        self.leg_actuators = np.array([[act_of_joint[int(j)] for j in leg] for leg in self.leg_joints])
        self.actuator_dof = model.jnt_dofadr[joint_of]
        self.actuator_qpos = model.jnt_qposadr[joint_of]
        self.sole_sites = np.array([model.site(f"fp_sole_{s}").id for s in SIDES])


class _LegIndex(NamedTuple):
    """Where both legs' quantities lie in the batch's arrays, the legs stacked in one order per robot.

    Flat indices into C-ordered ``(n, ...)`` arrays (``array.take(index)``):
    robot r's legs ``order[r]`` (0 left, 1 right), left then right at the
    start, stance then swing while walking.
    """

    joint: NDArray[np.intp]
    """(n, 2, 6, 3) into ``xaxis``/``xanchor`` ``(n, njnt, 3)``: each joint's x y z."""
    joint_yzx: NDArray[np.intp]
    """(n, 2, 6, 3) the same, components y z x."""
    joint_zxy: NDArray[np.intp]
    """(n, 2, 6, 3) components z x y."""
    sole: NDArray[np.intp]
    """(n, 2, 3) into ``site_xpos`` ``(n, nsite, 3)``: the sole point's x y z."""
    sole_yzx: NDArray[np.intp]
    """(n, 2, 1, 3) the same, components y z x (one per leg joint, broadcast)."""
    sole_zxy: NDArray[np.intp]
    """(n, 2, 1, 3) components z x y."""
    sole_rot: NDArray[np.intp]
    """(n, 2, 3, 3) into ``site_xmat`` ``(n, nsite, 9)``."""
    qpos: NDArray[np.intp]
    """(n, 2, 6) into ``qpos`` ``(n, nq)``."""
    dof: NDArray[np.intp]
    """(n, 2, 6) into ``qvel``, ``qfrc_bias`` ``(n, nv)``."""
    actuator: NDArray[np.intp]
    """(n, 2, 6) into ``(n, nu)`` actuator arrays."""
    torque_low: NDArray[np.float64]
    """(n, 2, 6) the joints' torque limits, −τ_max [N·m]."""
    torque_high: NDArray[np.float64]
    """(n, 2, 6) τ_max [N·m]."""


class _WalkError:
    """The walking controller's DLS right-hand sides, ``(n, 2 [stance, swing], 2 [pose, rate], 6 task)``.

    One array the controller overwrites every update through its named views;
    the stance rate's z and rotation rows are never written and stay 0 (the
    root does not move vertically nor turn).
    """

    def __init__(self, array: NDArray[np.float64]):
        self.array = array
        self.stance_position = array[:, 0, 0, :3]  # s* − s [m]
        self.swing_position = array[:, 1, 0, :3]  # f − s [m]
        self.rotations = array[:, :, 0, 3:]  # both soles' rotation errors [rad]
        self.stance_rate = array[:, 0, 1, :2]  # −v_r, horizontal [m/s]
        self.swing_rate = array[:, 1, 1, :3]  # ḟ − v_r − ω_r × (s − x_r) [m/s]
        self.swing_turn = array[:, 1, 1, 3:]  # −ω_r [rad/s]


def _chain(model, body, stop):
    """Bodies from ``body`` up to (not including) ``stop``, foot first."""
    out = []
    while body != stop:
        if body == 0:
            return None
        out.append(body)
        body = int(model.body_parentid[body])
    return out


def _ancestors(model, body):
    out = []
    while body != 0:
        out.append(body)
        body = int(model.body_parentid[body])
    return out


def _joint_names(model, bodies) -> list[str]:
    """The joints of ``bodies`` (given foot first), hip to foot."""
    import mujoco

    names = []
    for b in reversed(bodies):
        for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]):
            names.append(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint {j}")
    return names


def _require_chain(model, side: str, leg: tuple[str, ...], chain: list[str], top: int, foot: int) -> None:
    """``leg`` must be ``chain``, the six hinges from body ``top`` down to ``foot``."""
    if len(chain) != 6:
        raise ConfigError(
            f"humanoid.{side}_leg",
            list(leg),
            f"the chain from the foot to {model.body(top).name!r} has {len(chain)} joints "
            f"({', '.join(chain)}); footplace walks legs of 6 (3 hip, knee, 2 ankle)",
        )
    if tuple(chain) != tuple(leg):
        raise ConfigError(
            f"humanoid.{side}_leg",
            list(leg),
            f"must be the chain from the hip to the foot {model.body(foot).name!r}, in order: {chain}",
        )


def _check_leg(model, side: str, leg: tuple[str, ...]) -> None:
    """One leg on its own: the six hinges above its last joint's body, hip to foot, in order."""
    import mujoco

    foot = int(model.jnt_bodyid[model.joint(leg[-1]).id])
    bodies, count, body = [], 0, foot  # the bodies from the foot up, below the floating base
    while body != 0 and count < 6:
        first = model.body_jntadr[body]
        joints = range(first, first + model.body_jntnum[body])
        if any(model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE for j in joints):
            break  # the floating base
        bodies.append(body)
        count += len(joints)
        body = int(model.body_parentid[body])
    _require_chain(model, side, leg, _joint_names(model, bodies)[-6:], body, foot)


def _names_of(model, kind, count) -> list[str]:
    import mujoco

    return [mujoco.mj_id2name(model, kind, i) for i in range(count)]


def _known(model, kind, field: str, name: str, count: int) -> None:
    """Raise :class:`UnknownNameError` naming ``field`` if the model has no ``kind`` called ``name``."""
    names = _names_of(model, kind, count)
    if name not in names:
        from footplace.errors import UnknownNameError

        raise UnknownNameError(field, name, [n for n in names if n])


def _check_names(model, spec: HumanoidSpec):
    """The spec's base and legs against the model; returns (foot bodies, leg root, base body) ids."""
    import mujoco

    joints = set(_names_of(model, mujoco.mjtObj.mjOBJ_JOINT, model.njnt))
    if not joints.intersection((*spec.left_leg, *spec.right_leg)):
        raise ConfigError(
            "humanoid.model",
            spec.model,
            f"has none of the legs' joints ({spec.left_leg[0]!r}, ...: humanoid.left_leg, "
            "humanoid.right_leg): a spec names its own model's joints and bodies",
        )
    _known(model, mujoco.mjtObj.mjOBJ_BODY, "humanoid.base", spec.base, model.nbody)
    base = model.body(spec.base).id
    joint = model.body_jntadr[base]
    if model.body_jntnum[base] < 1 or model.jnt_type[joint] != mujoco.mjtJoint.mjJNT_FREE:
        raise ConfigError("humanoid.base", spec.base, "must be the body with the model's free joint")
    feet = []
    for side, leg in zip(SIDES, (spec.left_leg, spec.right_leg), strict=True):
        for i, name in enumerate(leg):
            _known(model, mujoco.mjtObj.mjOBJ_JOINT, f"humanoid.{side}_leg[{i}]", name, model.njnt)
            if model.jnt_type[model.joint(name).id] != mujoco.mjtJoint.mjJNT_HINGE:
                raise ConfigError(f"humanoid.{side}_leg[{i}]", name, "must be a hinge joint")
            if not any(model.actuator_trnid[a, 0] == model.joint(name).id for a in range(model.nu)):
                raise ConfigError(f"humanoid.{side}_leg[{i}]", name, "has no actuator in the model")
        _check_leg(model, side, leg)
        feet.append(int(model.jnt_bodyid[model.joint(leg[-1]).id]))
    shared = sorted(set(spec.left_leg) & set(spec.right_leg))
    if shared:
        raise ConfigError(
            "humanoid.right_leg", list(spec.right_leg), f"shares joints {shared} with humanoid.left_leg"
        )
    common = [b for b in _ancestors(model, feet[0]) if b in _ancestors(model, feet[1])]
    if not common:
        raise ConfigError("humanoid.left_leg", list(spec.left_leg), "the two legs share no body")
    root = common[0]
    for side, leg, foot in zip(SIDES, (spec.left_leg, spec.right_leg), feet, strict=True):
        _require_chain(model, side, leg, _joint_names(model, _chain(model, foot, root)), root, foot)
    return feet, root, base


def _check_tables(model, spec: HumanoidSpec) -> None:
    """The start pose's and the torque limits' joints: the model's, a start angle within its range."""
    import mujoco

    for name, angle in spec.start.items():
        field = f"humanoid.start.{name}"
        _known(model, mujoco.mjtObj.mjOBJ_JOINT, field, name, model.njnt)
        joint = model.joint(name).id
        if int(model.jnt_type[joint]) not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
            raise ConfigError(field, angle, "names a ball or free joint: a start pose gives hinge angles")
        low, high = model.jnt_range[joint]
        if model.jnt_limited[joint] and not low <= angle <= high:
            unit = "rad" if model.jnt_type[joint] == mujoco.mjtJoint.mjJNT_HINGE else "m"
            raise ConfigError(field, angle, f"must lie in the joint's range [{low:.4g}, {high:.4g}] {unit}")
    actuated = set(model.actuator_trnid[: model.nu, 0].tolist())
    for name in spec.torque_limits:
        field = f"humanoid.torque_limits.{name}"
        _known(model, mujoco.mjtObj.mjOBJ_JOINT, field, name, model.njnt)
        if model.joint(name).id not in actuated:
            raise ConfigError(field, spec.torque_limits[name], "limits a joint without an actuator")


_MODEL_FIELDS = (
    "model",
    "base",
    "left_leg",
    "right_leg",
    "sole",
    "sole_quat",
    "timestep",
    "integrator",
    "source",
)
"""The spec's fields its compiled model depends on (the others are checked against it)."""


def compile_humanoid(spec: HumanoidSpec):
    """The spec's model with footplace's sites and sensors, compiled; the spec checked against it first.

    Returns ``(model, layout)``: a fresh copy of the model each call (the
    compiled model is kept for the process, per :data:`_MODEL_FIELDS`: compiling
    the Menagerie meshes takes about a second and a half, and 80 MB).

    Raises:
        ConfigError: (``humanoid.FIELD``) a name the model lacks, a leg that is
            not a 6-hinge chain, a model that does not load, a sole off the
            foot or turned, a start angle outside its joint's range, a COM
            height above the stretched legs, a gain too stiff for the
            timestep (:func:`_check_fit`, :func:`_check_gains`).
    """
    import copy

    model_spec = HumanoidSpec(**{name: getattr(spec, name) for name in _MODEL_FIELDS})
    model, layout = _compiled(model_spec, str(spec.model_path()))
    _check_tables(model, spec)
    _check_below_stretched_legs("humanoid.com_height", spec.com_height, layout.highest_com, spec.name)
    _check_gains(spec, layout)
    return copy.deepcopy(model), layout


@functools.lru_cache(maxsize=8)
def _compiled(spec: HumanoidSpec, path: str):
    mujoco = require_mujoco()
    try:
        mjspec = mujoco.MjSpec.from_file(path)
        plain = mjspec.compile()
    except Exception as exc:  # MuJoCo's parser and compiler raise plain exceptions with a message
        reason = " ".join(str(exc).split())[:300]
        raise ConfigError("humanoid.model", spec.model, f"does not load: {reason}") from None
    feet, root, base = _check_names(plain, spec)
    highest = _check_fit(plain, spec, feet, base)
    data = mujoco.MjData(plain)
    mujoco.mj_kinematics(plain, data)
    for k, (side, foot) in enumerate(zip(SIDES, feet, strict=True)):
        body = mjspec.body(plain.body(foot).name)
        body.add_site(
            name=f"fp_sole_{side}",
            pos=list(spec.sole[k]),
            quat=list(spec.sole_quat[k]),
            size=[0.01, 0.01, 0.01],
        )
        low, high = _sole_box(plain, data, foot)
        centre, half = (low + high) / 2, (high - low) / 2 + _TOUCH_MARGIN
        body.add_site(
            name=f"fp_touch_{side}", pos=centre.tolist(), size=half.tolist(), type=mujoco.mjtGeom.mjGEOM_BOX
        )
    base_name = plain.body(base).name
    sensors = [
        ("com", mujoco.mjtSensor.mjSENS_SUBTREECOM, mujoco.mjtObj.mjOBJ_BODY, base_name),
        ("com_vel", mujoco.mjtSensor.mjSENS_SUBTREELINVEL, mujoco.mjtObj.mjOBJ_BODY, base_name),
        ("angmom", mujoco.mjtSensor.mjSENS_SUBTREEANGMOM, mujoco.mjtObj.mjOBJ_BODY, base_name),
    ]
    for side in SIDES:
        sensors += [
            (
                f"foot_pos_{side}",
                mujoco.mjtSensor.mjSENS_FRAMEPOS,
                mujoco.mjtObj.mjOBJ_SITE,
                f"fp_sole_{side}",
            ),
            (
                f"foot_vel_{side}",
                mujoco.mjtSensor.mjSENS_FRAMELINVEL,
                mujoco.mjtObj.mjOBJ_SITE,
                f"fp_sole_{side}",
            ),
            (f"touch_{side}", mujoco.mjtSensor.mjSENS_TOUCH, mujoco.mjtObj.mjOBJ_SITE, f"fp_touch_{side}"),
        ]
    root_name = plain.body(root).name
    sensors += [
        ("root_vel", mujoco.mjtSensor.mjSENS_FRAMELINVEL, mujoco.mjtObj.mjOBJ_BODY, root_name),
        ("root_angvel", mujoco.mjtSensor.mjSENS_FRAMEANGVEL, mujoco.mjtObj.mjOBJ_BODY, root_name),
    ]
    for name, kind, objtype, objname in sensors:
        mjspec.add_sensor(name=f"fp_{name}", type=kind, objtype=objtype, objname=objname)
    model = mjspec.compile()
    model.opt.timestep = spec.timestep
    model.opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{spec.integrator.upper()}")
    layout = _Layout(model, spec, feet, root, base)
    layout.highest_com = highest
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    layout.inertia = np.diag(full).copy()  # (nv,) each dof's inertia at qpos0, armature included [kg·m²]
    layout.servo = model.actuator_biastype == 1  # (nu,) position servos (the others: the stance gains)
    return model, layout


def _check_below_stretched_legs(
    field: str, com_height: float, highest: float, robot: str, note: str = ""
) -> None:
    """A COM height the stance leg can hold: below ``highest`` (:func:`_check_fit`), else ``field``'s."""
    if com_height >= highest:
        raise ConfigError(
            field,
            com_height,
            f"must be below {highest:.3g} m: the COM on {robot}'s stretched legs (its height above the hips "
            f"plus the legs' links){note}",
        )


def _check_gains(spec: HumanoidSpec, layout: _Layout) -> None:
    """Each gain against the least inertia I it moves (at ``qpos0``, armature included) and the timestep.

    A servo k_p, k_d on a joint of inertia I stepped every dt: k_p dt²/I ≤
    :data:`_MAX_STIFFNESS` and k_d dt/I ≤ :data:`_MAX_DAMPING`. Beyond, MuJoCo
    met commands above its limit (10^10, "Nan, Inf or huge value in CTRL")
    and reset the simulation.

    Raises:
        ConfigError: ``humanoid.GAIN`` naming the largest gain allowed.
    """
    inertia = layout.inertia
    legs = inertia[layout.leg_dofs]  # (2, 6) [kg·m²]
    upper = np.setdiff1d(np.arange(len(layout.servo)), layout.leg_actuators.ravel())
    no_servo = upper[~layout.servo[upper]]  # held with the stance gains
    stance = np.concatenate([legs[:, :4].ravel(), inertia[layout.actuator_dof[no_servo]]])
    moved = {
        "leg joints": legs.min(),
        "hips and knees": legs[:, :4].min(),
        "ankles": legs[:, 4:].min(),
        "hips, knees and joints without a servo": stance.min(),
    }
    dt = spec.timestep
    for name, joints in _GAIN_JOINTS.items():
        gain, stiffness = getattr(spec, name), name.endswith("_kp")
        step = dt**2 if stiffness else dt
        bound = _MAX_STIFFNESS if stiffness else _MAX_DAMPING
        if gain * step / moved[joints] > bound:
            ratio = "k_p dt²/I" if stiffness else "k_d dt/I"
            raise ConfigError(
                f"humanoid.{name}",
                gain,
                f"must be at most {bound * moved[joints] / step:.3g} with humanoid.timestep={dt:g} s: "
                f"{ratio} = {gain * step / moved[joints]:.3g} > {bound:g} on the {joints} "
                f"(I = {moved[joints]:.3g} kg·m²)",
            )


def _leg_points(model, data, spec: HumanoidSpec, k: int):
    """``(7, 3)`` leg ``k``'s joint anchors, hip to ankle, and its sole point, in the world [m]."""
    leg = (spec.left_leg, spec.right_leg)[k]
    ids = [model.joint(j).id for j in leg]
    foot = model.jnt_bodyid[ids[-1]]
    sole = data.xpos[foot] + data.xmat[foot].reshape(3, 3) @ np.array(spec.sole[k])
    return np.vstack([data.xanchor[ids], sole])


def _leg_length(points) -> float:
    """The stretched leg's length [m]: the sum of its links, hip anchor to sole point (``(7, 3)`` points)."""
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))


def _check_fit(model, spec: HumanoidSpec, feet, base) -> float:
    """The spec's soles and sole frames against the model's feet; the highest COM its legs hold.

    In the model's own pose (``qpos0``, the base upright): each sole point lies
    on its foot (within :data:`_SOLE_MARGIN` of the foot's collision geoms, in
    the foot's frame) and each sole frame is level and heads forward (x ahead, z
    up) within :data:`_MAX_SOLE_TURN` (as it does when the foot stands flat).

    Returns:
        the highest COM a stretched leg can hold [m]: the COM's height above
        the hip plus the leg's length (the sum of its links, hip to sole);
        ``com_height`` must stay below it.

    Raises:
        ConfigError: ``humanoid.sole``, ``humanoid.sole_quat`` (``.left``,
            ``.right`` where the sides differ).
    """
    import mujoco

    data = mujoco.MjData(model)
    data.qpos[:] = model.qpos0
    base_q = model.jnt_qposadr[model.body_jntadr[base]]
    data.qpos[base_q + 3 : base_q + 7] = (1.0, 0.0, 0.0, 0.0)
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    highest = math.inf
    for k, (side, foot) in enumerate(zip(SIDES, feet, strict=True)):
        field = "humanoid.sole" if spec.sole[0] == spec.sole[1] else f"humanoid.sole.{side}"
        low, high = _sole_box(model, data, foot)
        low, high = low - _SOLE_MARGIN, high + _SOLE_MARGIN
        sole = np.array(spec.sole[k])
        if np.any(sole < low) or np.any(sole > high):
            bounds = ", ".join(
                f"{a} [{lo:.3g}, {hi:.3g}]" for a, lo, hi in zip("xyz", low, high, strict=True)
            )
            reason = f"must lie on the foot, in its frame {bounds} m (its contact geoms)"
            raise ConfigError(field, list(spec.sole[k]), reason)
        frame = np.empty(9)
        mujoco.mju_quat2Mat(frame, np.array(spec.sole_quat[k]))
        world = data.xmat[foot].reshape(3, 3) @ frame.reshape(3, 3)  # the sole frame in the world
        turn = math.degrees(math.acos(min(max((float(np.trace(world)) - 1.0) / 2.0, -1.0), 1.0)))
        if turn > _MAX_SOLE_TURN:
            same = spec.sole_quat[0] == spec.sole_quat[1]
            raise ConfigError(
                "humanoid.sole_quat" if same else f"humanoid.sole_quat.{side}",
                list(spec.sole_quat[k]),
                f"turns the sole {turn:.0f}° from level and heading forward in the model's own pose (qpos0); "
                f"it must be within {_MAX_SOLE_TURN:g}° of it (level, x forward, where the foot stands flat)",
            )
        points = _leg_points(model, data, spec, k)
        highest = min(highest, float(data.subtree_com[base][2] - points[0, 2]) + _leg_length(points))
    return highest


def _sole_box(model, data, foot):
    """Bounds ``(low, high)`` (3,) of the foot body's colliding geoms in its own frame [m].

    A geom collides when its ``contype``/``conaffinity`` say so or an explicit
    ``<contact><pair>`` names it (the Menagerie's Apollo).
    """
    rot, origin = data.xmat[foot].reshape(3, 3), data.xpos[foot]
    paired = set(model.pair_geom1.tolist()) | set(model.pair_geom2.tolist())  # explicit <contact><pair>s
    corners = []
    for g in range(model.ngeom):
        collides = model.geom_contype[g] != 0 or model.geom_conaffinity[g] != 0 or g in paired
        if model.geom_bodyid[g] != foot or not collides:
            continue
        aabb = model.geom_aabb[g]  # centre (3) and half sizes (3) in the geom's frame
        geom_rot, geom_pos = data.geom_xmat[g].reshape(3, 3), data.geom_xpos[g]
        for signs in np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).T.reshape(-1, 3):
            local = aabb[:3] + signs * aabb[3:]
            world = geom_pos + geom_rot @ local
            corners.append(rot.T @ (world - origin))
    if not corners:
        raise ConfigError("humanoid.sole", model.body(foot).name, "the foot body has no colliding geom")
    corners = np.array(corners)
    return corners.min(axis=0), corners.max(axis=0)


class HumanoidRobot(Robot):
    """A humanoid of a :class:`HumanoidSpec`, walking in 3D (d = 2).

    Args:
        spec: the robot spec.

    Attributes (besides :class:`Robot`'s):
        spec: the spec.
        layout: joint, actuator and site indices.
    """

    def __init__(self, spec: HumanoidSpec):
        if not isinstance(spec, HumanoidSpec):
            raise ConfigError("humanoid", type(spec).__name__, "must be a HumanoidSpec")
        self.spec = spec
        self.model, self.layout = compile_humanoid(spec)
        model = self.model
        self.name = f"humanoid-{spec.name}"
        self.axes = 2
        self.dt = float(spec.timestep)
        self.gravity = float(-model.opt.gravity[2])
        if not self.gravity > 0:
            raise ConfigError("humanoid.model", spec.model, "needs gravity along −z")
        self.mass = float(np.sum(model.body_mass))
        self.foot_height = 0.0
        self.base_body = self.layout.base
        self.starts_standing = True  # step 0 lifts the right foot out of double support
        self.sensor = {}
        for i in range(model.nsensor):
            s = model.sensor(i)
            if s.name.startswith("fp_"):
                self.sensor[s.name[3:]] = slice(int(s.adr[0]), int(s.adr[0] + s.dim[0]))
        missing = [s for s in SENSORS if s not in self.sensor]
        if missing:  # pragma: no cover - compile_humanoid adds them all
            raise ConfigError("humanoid", spec.name, f"model lacks sensors {missing}")
        lay = self.layout
        joint_of = model.actuator_trnid[:, 0]
        # the model's own gains hold the upper body; the legs' are the spec's (set per role)
        self._kp_model = -model.actuator_biasprm[:, 1].copy()
        self._kd_model = -model.actuator_biasprm[:, 2].copy()
        no_servo = model.actuator_biastype != 1  # not a position servo: hold with the stance gains
        self._kp_model[no_servo], self._kd_model[no_servo] = spec.stance_kp, spec.stance_kd
        limit = np.where(model.jnt_actfrclimited[joint_of], model.jnt_actfrcrange[joint_of, 1], np.inf)
        forcelimit = np.where(model.actuator_forcelimited, model.actuator_forcerange[:, 1], np.inf)
        limit = np.minimum(limit, forcelimit)
        for name, value in spec.torque_limits.items():
            limit[joint_of == model.joint(name).id] = np.minimum(
                limit[joint_of == model.joint(name).id], value
            )
        self._torque_limit = limit  # (nu,) [N·m]
        model.actuator_gaintype[:] = 0  # fixed gain
        model.actuator_gainprm[:, :] = 0.0
        model.actuator_gainprm[:, 0] = 1.0
        model.actuator_biastype[:] = 1  # affine: force = u + b1 q + b2 q̇
        model.actuator_biasprm[:, :] = 0.0
        model.actuator_biasprm[:, 1] = -self._kp_model
        model.actuator_biasprm[:, 2] = -self._kd_model
        model.actuator_ctrllimited[:] = 0
        model.actuator_forcelimited[:] = 0  # the joint's actuatorfrcrange still clamps
        self._upper = np.setdiff1d(np.arange(model.nu), lay.leg_actuators.ravel())
        self._hold = None

    @property
    def key(self) -> tuple:
        return ("humanoid", self.spec)

    def check_gait(self, gait: GaitSpec) -> None:
        _check_below_stretched_legs(
            "gait.com_height",
            gait.com_height,
            self.layout.highest_com,
            self.spec.name,
            "; so must walker.com_height, which it equals in a scenario",
        )
        if gait.control_period > 4 * self.dt + 1e-12:
            raise ConfigError(
                "gait.control_period",
                gait.control_period,
                f"must be at most 4 physics steps ({4 * self.dt:g} s) for the whole-body controller",
            )

    # ------------------------------------------------------------------ setup
    def attach(self, views: BatchViews, gait: GaitSpec) -> None:
        self.views, self.gait = views, gait
        b = views.batch
        self.n = n = views.qpos.shape[0]
        self._ar = np.arange(n)
        self._xanchor, self._xaxis = b.bind("xanchor"), b.bind("xaxis")
        self._xpos, self._xmat = b.bind("xpos"), b.bind("xmat")
        self._site_xpos, self._site_xmat = b.bind("site_xpos"), b.bind("site_xmat")
        self._qfrc_bias = b.bind("qfrc_bias")
        self._bias = b.expand("actuator_biasprm")
        s = self.spec
        ankle = 0.0 if gait.ankle == "passive" else s.stiff_ankle_kp
        # leg gains per role (0 stance, 1 swing), joints hip ×3, knee, ankle ×2
        self._role_kp = np.array([[s.stance_kp] * 4 + [ankle] * 2, [s.swing_kp] * 6])
        self._role_kd = np.array([[s.stance_kd] * 4 + [s.ankle_kd] * 2, [s.swing_kd] * 6])
        self._kp = np.tile(self._kp_model, (n, 1))
        self._kd = np.tile(self._kd_model, (n, 1))
        self._passive = gait.ankle == "passive"
        self._oracle_height = gait.height_signal == "oracle"
        self._weight = self.mass * self.gravity  # M g [N]
        self._planted = np.zeros((n, 2, 3))  # where each foot stands (its sole point on the floor) [m]
        self._stance = np.zeros(n, np.intp)
        self._planted_stance = np.zeros((n, 3))  # the stance foot's planted point [m]
        lay = self.layout
        self._left_right = self._roles = self._leg_index(np.tile(np.arange(2), (n, 1)))
        robot = self._ar[:, None]
        self._upper_index = robot * self.model.nu + self._upper  # (n, k) flat into (n, nu)
        self._upper_dof_index = robot * self.model.nv + lay.actuator_dof[self._upper]  # flat into (n, nv)
        self._upper_limit = self._torque_limit[self._upper]
        self._upper_low = -self._upper_limit
        self._u_hold = np.zeros(len(self._upper))
        self._wanted = np.broadcast_to(np.eye(3), (n, 2, 3, 3)).copy()  # the soles' wanted rotations
        self._error = _WalkError(np.zeros((n, 2, 2, 6)))

    def _leg_index(self, order: NDArray[np.intp]) -> _LegIndex:
        """The :class:`_LegIndex` of the legs ``order`` ``(n, 2)`` (0 left, 1 right) of each robot."""
        model, lay = self.model, self.layout
        robot = np.arange(self.n)[:, None, None]  # (n, 1, 1)
        joints, sites = lay.leg_joints[order], lay.sole_sites[order][..., None]  # (n, 2, 6), (n, 2, 1)
        actuators, dofs = lay.leg_actuators[order], lay.leg_dofs[order]
        limit = self._torque_limit[actuators]
        joint = ((robot * model.njnt + joints) * 3)[..., None]  # (n, 2, 6, 1) each joint's x
        sole = (robot * model.nsite + sites) * 3  # (n, 2, 1) each sole's x
        return _LegIndex(
            joint=joint + np.arange(3),
            joint_yzx=joint + YZX,
            joint_zxy=joint + ZXY,
            sole=sole + np.arange(3),
            sole_yzx=(sole + YZX)[:, :, None, :],
            sole_zxy=(sole + ZXY)[:, :, None, :],
            sole_rot=((robot * model.nsite + sites) * 9 + np.arange(9)).reshape(self.n, 2, 3, 3),
            qpos=robot * model.nq + lay.leg_qpos[order],
            dof=robot * model.nv + dofs,
            actuator=robot * model.nu + actuators,
            torque_low=-limit,
            torque_high=limit,
        )

    # ------------------------------------------------------------------ protocol
    def set_roles(self, stance, which) -> None:
        lay = self.layout
        rows = np.flatnonzero(which)
        if rows.size == 0:
            return
        for role, legs in ((0, stance), (1, 1 - stance)):
            ids = lay.leg_actuators[legs[rows]]  # (m, 6)
            self._kp[rows[:, None], ids] = self._role_kp[role]
            self._kd[rows[:, None], ids] = self._role_kd[role]
        self._write_gains(rows)

    def _write_gains(self, rows=None):
        rows = slice(None) if rows is None else rows
        self._bias[rows, :, 1] = -self._kp[rows]
        self._bias[rows, :, 2] = -self._kd[rows]
        self._index_gains()

    def _index_gains(self):
        """The legs' gains in the walking controller's leg order (stance, swing), ``(n, 2, 6)`` each."""
        self._kp_roles = self._kp.take(self._roles.actuator)
        self._kd_roles = self._kd.take(self._roles.actuator)

    def begin_step(self, stance) -> None:
        self._stance = np.asarray(stance, np.intp).copy()
        self._roles = self._leg_index(np.stack([self._stance, 1 - self._stance], axis=1))
        self._index_gains()
        sole = self._site_xpos[self._ar, self.layout.sole_sites[self._stance]]
        self._planted[self._ar, self._stance] = sole
        self._planted[self._ar, self._stance, 2] = 0.0
        self._planted_stance = self._planted[self._ar, self._stance]  # (n, 3), held over the step

    def upright(self, fall_tilt: float) -> NDArray[np.bool_]:
        quat = self._xmat[:, self.layout.base]  # (n, 9): R₂₂ = cos(tilt)
        return quat[:, 8] >= math.cos(fall_tilt)

    def controls(self, stance, target, target_rate):
        """Actuator commands u for walking (the module docstring), and zero rates (held between updates)."""
        u = self._walk_controls(target, target_rate)
        return u, np.zeros(u.shape)

    # ------------------------------------------------------------------ the controller
    def _legs(self, index: _LegIndex):
        """Both legs' kinematics in ``index``'s leg order: Jacobian, lever, sole, its frame, q, q̇, bias, axes.

        Arrays ``(n, 2, ...)``: the Jacobian ``(n, 2, 6 task, 6 joints)``, the
        lever a_j × (s − o_j) ``(n, 2, 6, 3)`` (o_j the joint's anchor), the
        joints' axes a_j ``(n, 2, 6, 3)``.
        """
        xaxis, xanchor, site_xpos = self._xaxis, self._xanchor, self._site_xpos
        axis = xaxis.take(index.joint)  # (n, 2, 6, 3)
        # a_j × (s − o_j) = a_yzx (s − o)_zxy − a_zxy (s − o)_yzx
        arm_zxy = site_xpos.take(index.sole_zxy) - xanchor.take(index.joint_zxy)
        arm_yzx = site_xpos.take(index.sole_yzx) - xanchor.take(index.joint_yzx)
        lin = xaxis.take(index.joint_yzx) * arm_zxy - xaxis.take(index.joint_zxy) * arm_yzx
        jac = np.concatenate([lin, axis], axis=-1).swapaxes(-1, -2)  # (n, 2, 6 task, 6 joints)
        q = self.views.qpos.take(index.qpos)
        qd = self.views.qvel.take(index.dof)
        bias = self._qfrc_bias.take(index.dof)
        sole_rot = self._site_xmat.take(index.sole_rot)
        return jac, lin, site_xpos.take(index.sole), sole_rot, q, qd, bias, axis

    def _state(self):
        sd, s = self.views.sensordata, self.sensor
        root = self.layout.leg_root
        return (
            sd[:, s["com"]],
            sd[:, s["com_vel"]],
            self._xpos[:, root],
            self._xmat[:, root].reshape(-1, 3, 3),
            sd[:, s["root_vel"]],
            sd[:, s["root_angvel"]],
        )

    def _finish(self, targets, rates, torques, index: _LegIndex, kp, kd):
        """u for every actuator: the legs' from ``(n, 2, 6)`` targets, rates, feed-forward and gains in
        ``index``'s leg order, u = k_p q* + k_d q̇* + clip(τ_ff, ±τ_max); the upper body holds its pose."""
        u = np.empty((self.n, self.model.nu))
        bias = self._qfrc_bias.take(self._upper_dof_index)  # (n, k) the upper body's bias forces [N·m]
        bias = np.minimum(np.maximum(bias, self._upper_low), self._upper_limit)
        u.put(self._upper_index, self._u_hold + bias)
        torques = np.minimum(np.maximum(torques, index.torque_low), index.torque_high)
        u.put(index.actuator, kp * targets + kd * rates + torques)
        if not np.isfinite(u).all():  # a fallen or blown-up robot: hold still (it is frozen anyway)
            u[~np.isfinite(u)] = 0.0
        return u

    def _walk_controls(self, target, target_rate):
        """One update of the walking controller: a DLS step for each leg (the module docstring).

        The legs are stacked (stance, swing) per robot (:meth:`begin_step`).
        """
        g = self.gait
        jac, lin, sole, sole_rot, q, qd, bias, _ = self._legs(self._roles)
        com, com_vel, root_x, root_rot, root_v, root_w = self._state()
        # stance: the foot where it stands, seen from the root as if the root stood upright at the height
        # that holds the COM at z_c (its height above the stance sole, c_z − s_z, the legs' kinematics;
        # the oracle: c_z, the true height above the floor); swing: the sole at the trajectory's point, flat
        stance_sole, swing_sole = sole[:, 0], sole[:, 1]
        offset = self._planted_stance - root_x
        offset[:, 2] -= g.com_height - com[:, 2]
        if self._oracle_height:
            offset[:, 2] += stance_sole[:, 2]
        seen = root_x + (root_rot @ offset[..., None])[..., 0]
        error = self._error  # (robot, [stance, swing] leg, [pose error, rate], task), overwritten in place
        np.subtract(seen, stance_sole, out=error.stance_position)
        np.subtract(target, swing_sole, out=error.swing_position)
        # the soles' wanted rotations: the root's for the stance (as seen from an upright root the planted
        # foot is flat), the identity (flat, heading x) for the swing foot
        self._wanted[:, 0] = root_rot
        error.rotations[...] = _rotation_error(self._wanted, sole_rot)
        np.negative(root_v[:, :2], out=error.stance_rate)  # the root moves on horizontally, without turning
        np.subtract(target_rate - root_v, cross(root_w, swing_sole - root_x), out=error.swing_rate)
        np.negative(root_w, out=error.swing_turn)
        step = _dls(jac, error.array)  # (n, 2, 2, 6)
        targets = q + step[:, :, 0]
        rates = step[:, :, 1]
        # feed-forward: bias forces; the stance leg carries the weight through its sole
        height = np.maximum(com[:, 2:3] - stance_sole[:, 2:3], 0.05)
        force = self._weight * (com - stance_sole) / height  # (n, 3)
        torques = bias
        torques[:, 0] -= (lin[:, 0] @ force[:, :, None])[..., 0]  # J_sᵀ F, (n, 6)
        if self._passive:  # the stance ankle: no stiffness, no feed-forward (its damping is the gains')
            targets[:, 0, 4:] = q[:, 0, 4:]
            rates[:, 0, 4:] = qd[:, 0, 4:]
            torques[:, 0, 4:] = 0.0
        return self._finish(targets, rates, torques, self._roles, self._kp_roles, self._kd_roles)

    def _double_support_controls(self, com_target, com_rate, kc=3.0, kv=0.1):
        """Both feet stand (stiff ankles); the root moves so that the COM follows ``com_target`` (n, 3).

        The root's wanted position is x_r + k_c (c* − c) + k_v (ċ* − ċ), upright;
        each foot carries the share of the weight its lateral distance to the
        COM gives it, with the centre of pressure under the COM.
        """
        index = self._left_right
        jac, lin, sole, sole_rot, q, qd, bias, axis = self._legs(index)
        anchor = self._xanchor.take(index.joint)  # (n, 2, 6, 3)
        com, com_vel, root_x, root_rot, root_v, root_w = self._state()
        wanted_root = root_x + kc * (com_target - com) + kv * (com_rate - com_vel)
        seen = (
            root_x[:, None, :]
            + (root_rot[:, None] @ (self._planted - wanted_root[:, None, :])[..., None])[..., 0]
        )
        error = np.zeros((self.n, 2, 2, 6))
        error[:, :, 0, :3] = seen - sole
        error[:, :, 0, 3:] = _rotation_error(root_rot[:, None], sole_rot)
        error[:, :, 1, :3] = -com_rate[:, None, :]
        step = _dls(jac, error)
        targets, rates = q + step[:, :, 0], step[:, :, 1]
        span = sole[:, 0, 1] - sole[:, 1, 1]
        share_left = np.clip((com[:, 1] - sole[:, 1, 1]) / np.where(np.abs(span) > 1e-6, span, 1.0), 0.0, 1.0)
        share = np.stack([share_left, 1.0 - share_left], axis=1)  # (n, 2)
        point = self._planted.copy()
        point[..., 0] = com[:, None, 0]  # the centre of pressure under the COM
        lever = cross(axis, point[:, :, None, :] - anchor)  # (n, 2, 6, 3)
        torques = bias - lever[..., 2] * (share * self.mass * self.gravity)[:, :, None]
        kp, kd = self._kp.take(index.actuator), self._kd.take(index.actuator)
        return self._finish(targets, rates, torques, index, kp, kd)

    # ------------------------------------------------------------------ the start
    def reset(self, initial_com_rel_stance, initial_velocity) -> None:
        """The start pose on the floor, then double support to the initial state (module docstring)."""
        import mujoco

        views, s, g = self.views, self.spec, self.gait
        qpos = self._start_pose()
        self._hold = qpos[self.layout.actuator_qpos].copy()
        self._u_hold = self._kp_model[self._upper] * self._hold[self._upper]
        views.qpos[:] = qpos
        views.qvel[:] = 0.0
        views.batch.forward(stage=mujoco.mjtStage.mjSTAGE_VEL)
        for leg in (0, 1):
            self._planted[:, leg] = self._site_xpos[:, self.layout.sole_sites[leg]]
        self._planted[..., 2] = 0.0
        self._double_support_gains()
        com0 = views.sensordata[:, self.sensor["com"]].copy()
        left = self._planted[:, 0]
        end = np.zeros((self.n, 3))
        end[:, :2] = left[:, :2] + initial_com_rel_stance
        end[:, 2] = g.com_height
        velocity = np.zeros((self.n, 3))
        velocity[:, :2] = initial_velocity
        shift = s.shift_time
        start = end - velocity * shift / 2  # where the shift starts, at rest
        ticks = int(round(s.settle_time / self.dt))
        for k in range(ticks):
            blend, rate = min_jerk(k / ticks)
            self._double_support_step(com0 + (start - com0) * blend, (start - com0) * (rate / s.settle_time))
        ticks = int(round(shift / self.dt))
        for k in range(ticks):  # cubic Hermite from (start, 0) to (end, velocity)
            x = k / ticks
            h01, h11 = 3 * x * x - 2 * x**3, x**3 - x * x
            d01, d11 = (6 * x - 6 * x * x) / shift, (3 * x * x - 2 * x) / shift
            target = start + (end - start) * h01 + velocity * (shift * h11)
            rate = (end - start) * d01 + velocity * (shift * d11)
            self._double_support_step(target, rate)
        self._kp[:], self._kd[:] = self._kp_model, self._kd_model
        self._write_gains()

    def _double_support_gains(self):
        s, lay = self.spec, self.layout
        kp = np.array([s.stance_kp] * 4 + [s.double_support_ankle_kp] * 2)
        kd = np.array([s.double_support_kd] * 4 + [s.double_support_ankle_kd] * 2)
        for leg in (0, 1):
            self._kp[:, lay.leg_actuators[leg]] = kp
            self._kd[:, lay.leg_actuators[leg]] = kd
        self._write_gains()

    def _double_support_step(self, target, rate):
        import mujoco

        self.views.ctrl[:] = self._double_support_controls(target, rate)
        self.views.batch.step(stage=mujoco.mjtStage.mjSTAGE_VEL)

    def _start_pose(self):
        """qpos: the spec's start angles, the legs solved for flat feet ``step_width`` apart on the floor."""
        import mujoco

        model, s, lay = self.model, self.spec, self.layout
        data = mujoco.MjData(model)
        qpos = model.key_qpos[0].copy() if model.nkey else model.qpos0.copy()
        base_q = model.jnt_qposadr[model.body_jntadr[lay.base]]
        qpos[base_q + 3 : base_q + 7] = (1.0, 0.0, 0.0, 0.0)
        for name, value in s.start.items():
            qpos[model.jnt_qposadr[model.joint(name).id]] = value
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        root = data.xpos[lay.leg_root].copy()
        height = float(np.mean(data.site_xpos[lay.sole_sites, 2]))
        goal = np.array([[root[0], root[1] + side * s.step_width / 2, height] for side in (1.0, -1.0)])
        for _ in range(50):
            data.qpos[:] = qpos
            mujoco.mj_kinematics(model, data)
            for leg in (0, 1):
                joints = lay.leg_joints[leg]
                axis, anchor = data.xaxis[joints], data.xanchor[joints]
                sole = data.site_xpos[lay.sole_sites[leg]]
                jac = np.concatenate([np.cross(axis, sole - anchor), axis], axis=1).T  # (6, 6)
                rot = data.site_xmat[lay.sole_sites[leg]].reshape(3, 3)
                error = np.concatenate([goal[leg] - sole, _rotation_error(np.eye(3), rot)])
                step = jac.T @ np.linalg.solve(jac @ jac.T + _DLS * np.eye(6), error)
                qpos[lay.leg_qpos[leg]] += step
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        sole = data.site_xpos[lay.sole_sites]
        if np.abs(sole - goal).max() > 1e-3:
            for leg in (0, 1):  # the hip and the leg's length do not depend on the leg's joints
                hip = data.xanchor[lay.leg_joints[leg, 0]]
                length = _leg_length(np.vstack([data.xanchor[lay.leg_joints[leg]], sole[leg]]))
                distance = float(np.linalg.norm(goal[leg] - hip))
                if distance > length:
                    raise ConfigError(
                        "humanoid.step_width",
                        s.step_width,
                        f"the feet cannot stand {s.step_width:g} m apart: that is {distance:.3g} m from "
                        f"a hip, the legs are {length:.3g} m long",
                    )
            raise ConfigError(
                "humanoid.start",
                s.start,
                f"the legs cannot put the feet flat humanoid.step_width={s.step_width:g} m apart from this "
                "start pose",
            )
        for joint in lay.leg_joints.ravel():  # the legs solved within their joints' ranges
            angle, (low, high) = qpos[model.jnt_qposadr[joint]], model.jnt_range[joint]
            if model.jnt_limited[joint] and not low - _RANGE_SLACK <= angle <= high + _RANGE_SLACK:
                raise ConfigError(
                    "humanoid.start",
                    s.start,
                    f"the legs put the feet flat humanoid.step_width={s.step_width:g} m apart from this "
                    f"start pose only with {model.joint(joint).name} at {angle:.3g} rad, outside its "
                    f"range [{low:.3g}, {high:.3g}]",
                )
        qpos[base_q + 2] -= sole[:, 2].min()  # on the floor
        qpos[base_q] -= sole[0, 0]
        qpos[base_q + 1] -= sole[0, 1]  # the left sole at (0, 0)
        return qpos
