"""The code-generated biped as a :class:`~footplace.sim.mujoco.robots.Robot`: a box torso on telescoping legs.

Its model is written from a :class:`~footplace.sim.mujoco.BipedSpec`
(:mod:`footplace.sim.mujoco.robots.biped_model`); its controller is the
vectorised numpy law of :mod:`footplace.sim.mujoco.robots.biped_controller`:
stance knee for the COM height (``gait.height_signal``: by default the
robot's kinematic estimate, the COM above the stance contact point; the true
height as the named oracle), stance hip for the torso, swing leg by the
closed-form inverse kinematics of its roll-pitch-prismatic chain. The
tracked foot point is the sphere foot's centre (``foot_height`` = its
radius); the contact point is its floor projection. The sphere foot is a
point contact: the biped's ankle is passive by construction.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from footplace.errors import ConfigError
from footplace.sim.mujoco.robots.base import SIDES, BatchViews, Robot
from footplace.sim.mujoco.robots.biped_controller import leg_ik, torso_attitude
from footplace.sim.mujoco.robots.biped_model import BipedModel, compile_biped
from footplace.sim.mujoco.spec import BipedSpec, GaitSpec

__all__ = ["BipedRobot"]


# row-wise products, elementwise and summed in a fixed order: a walker's numbers never depend on
# its batch-mates (einsum, matmul and BLAS may sum differently for different batch sizes)
def _dot(a, b):
    """Row-wise dot product of ``(n, k)`` arrays → ``(n,)``."""
    out = a[:, 0] * b[:, 0]
    for i in range(1, a.shape[1]):
        out = out + a[:, i] * b[:, i]
    return out


def _rotate(rot, v):
    """R v per row: ``(n, 3, 3)``, ``(n, 3)`` → ``(n, 3)``."""
    return np.stack([_dot(rot[:, i, :], v) for i in range(3)], axis=1)


def _rotate_back(rot, v):
    """Rᵀ v per row: ``(n, 3, 3)``, ``(n, 3)`` → ``(n, 3)``."""
    return np.stack([_dot(rot[:, :, i], v) for i in range(3)], axis=1)


class BipedRobot(Robot):
    """The biped of ``spec``, planar (d = 1) or 3D (d = 2), with its gait's COM height.

    Args:
        spec: body, contact and gain parameters.
        variant: ``"planar"`` or ``"3d"``.

    Attributes (besides :class:`Robot`'s):
        layout: the compiled :class:`~footplace.sim.mujoco.BipedModel`.
        spec: the :class:`~footplace.sim.mujoco.BipedSpec`.
    """

    def __init__(self, spec: BipedSpec | None = None, variant: str = "planar"):
        self.spec = BipedSpec() if spec is None else spec
        self.layout: BipedModel = compile_biped(self.spec, variant)
        self.variant = self.layout.variant
        self.name = f"biped-{self.variant}"
        self.axes = 2 if self.variant == "3d" else 1
        self.model = self.layout.model
        self.dt = float(self.spec.timestep)
        self.gravity = float(self.spec.gravity)
        self.mass = float(self.spec.total_mass)
        self.foot_height = float(self.spec.foot_radius)
        self.base_body = self.model.body("torso").id
        self.sensor = self.layout.sensor

    @property
    def key(self) -> tuple:
        return ("biped", self.variant, self.spec)

    # ------------------------------------------------------------------ setup
    def check_gait(self, gait: GaitSpec) -> None:
        """The gait must be reachable by the legs (:meth:`GaitSpec.check_fits`), its ankle passive."""
        gait.check_fits(self.spec)
        if gait.ankle != "passive":
            raise ConfigError(
                "gait.ankle", gait.ankle, "the biped's sphere feet have no ankle: 'passive' only"
            )

    def attach(self, views: BatchViews, gait: GaitSpec) -> None:
        self.views, self.gait = views, gait
        self._oracle_height = gait.height_signal == "oracle"
        lay, s = self.layout, self.spec
        b = views.batch
        n = self.n = views.qpos.shape[0]
        self._arange = np.arange(n)
        self._gain = b.expand("actuator_gainprm")
        self._bias = b.expand("actuator_biasprm")
        nj = len(lay.joints)
        # servo gains per leg joint and role, (role, j, 2) with role 0 stance, 1 swing
        stance = {
            "hip_roll": (s.torso_kp, s.torso_kd),
            "hip_pitch": (s.torso_kp, s.torso_kd),
            "knee": (s.stance_height_kp, s.stance_height_kd),
        }
        swing = {
            "hip_roll": (s.swing_hip_kp, s.swing_hip_kd),
            "hip_pitch": (s.swing_hip_kp, s.swing_hip_kd),
            "knee": (s.swing_knee_kp, s.swing_knee_kd),
        }
        self._role_gains = np.array([[stance[j] for j in lay.joints], [swing[j] for j in lay.joints]])
        self._nj, self._knee, self._pitch = nj, nj - 1, nj - 2
        sd = lay.sensor
        # sensordata columns of (kind: hip, foot) x (side) x (position, velocity) x xyz, (2, 2, 2, 3)
        self._legs_cols = np.array(
            [
                [
                    [
                        np.arange(sd[f"{kind}_{what}_{side}"].start, sd[f"{kind}_{what}_{side}"].stop)
                        for what in ("pos", "vel")
                    ]
                    for side in SIDES
                ]
                for kind in ("hip", "foot")
            ]
        )
        self._prev_swing_torque = np.zeros((n, nj))
        # leg COM distance from the hip along the leg at knee 0, and the masses the legs carry [m], [kg]
        self._leg_com = (
            s.thigh_mass * s.thigh_length / 2
            + s.shank_mass * (s.leg_length - s.shank_length / 2)
            + s.foot_mass * s.leg_length
        ) / s.leg_mass
        self._lower_mass = s.shank_mass + s.foot_mass
        self._supported_mass = s.total_mass - self._lower_mass

    def legs(self, sensordata: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """Hip and foot-centre positions and velocities ``(n, 2 kind, 2 side, 2 pos/vel, 3)`` [m], [m/s]."""
        sd = self.views.sensordata if sensordata is None else sensordata
        return sd[:, self._legs_cols]

    def attitude(self):
        """Torso rotation (n, 3, 3), pitch, roll (n,) [rad] and world angular velocity (n, 3) [rad/s]."""
        q, v = self.views.qpos, self.views.qvel
        if self.variant == "3d":
            rot, pitch, roll = torso_attitude(q[:, 3:7])
            omega = _rotate(rot, v[:, 3:6])
        else:
            pitch = q[:, 2].copy()
            c, s = np.cos(pitch), np.sin(pitch)
            rot = np.zeros((self.n, 3, 3))
            rot[:, 0, 0], rot[:, 0, 2], rot[:, 1, 1], rot[:, 2, 0], rot[:, 2, 2] = c, s, 1.0, -s, c
            roll = np.zeros(self.n)
            omega = np.zeros((self.n, 3))
            omega[:, 1] = v[:, 2]
        return rot, pitch, roll, omega

    # ------------------------------------------------------------------ protocol
    def reset(self, initial_com_rel_stance, initial_velocity) -> None:
        """Each biped on its left foot, COM at ``gait.com_height`` with the given offset and velocity."""
        import mujoco

        data = mujoco.MjData(self.model)
        for i in range(self.n):
            qpos, qvel = self._initial_state(data, initial_com_rel_stance[i], initial_velocity[i])
            self.views.qpos[i] = qpos
            self.views.qvel[i] = qvel
        self._prev_swing_torque[:] = 0.0

    def set_roles(self, stance, which) -> None:
        """Stance gains on each stance leg's servos and swing gains on the other's, for robots ``which``."""
        lay = self.layout
        rows = np.flatnonzero(which)[:, None]
        for role, legs in ((0, stance), (1, 1 - stance)):
            ids = lay.servo[legs[which]]  # (m, j)
            kp, kd = self._role_gains[role, :, 0], self._role_gains[role, :, 1]
            self._gain[rows, ids, 0] = kp
            self._bias[rows, ids, 0] = 0.0
            self._bias[rows, ids, 1] = -kp
            self._bias[rows, ids, 2] = -kd

    def begin_step(self, stance) -> None:
        """Per-robot columns of the step's stance and swing quantities (fixed within a step).

        One gather from ``sensordata`` (n, 24): COM, COM velocity, stance hip,
        stance foot, swing hip, swing hip velocity, swing foot, stance foot
        velocity; one from qpos
        and qvel (n, j): the stance leg's joints; and the permutation taking
        the controller's (n, 4 j) [stance servo, stance motor, swing servo,
        swing motor] to MuJoCo's actuator order.
        """
        lay, st, sw = self.layout, stance, 1 - stance
        cols = self._legs_cols  # (kind, side, pos/vel, 3)
        sd = lay.sensor
        com = np.arange(sd["com"].start, sd["com"].stop)
        comv = np.arange(sd["com_vel"].start, sd["com_vel"].stop)
        self._gather = np.concatenate(
            [
                np.broadcast_to(com, (self.n, 3)),
                np.broadcast_to(comv, (self.n, 3)),
                cols[0, st, 0],
                cols[1, st, 0],
                cols[0, sw, 0],
                cols[0, sw, 1],
                cols[1, sw, 0],
                cols[1, st, 1],
            ],
            axis=1,
        )
        self._stance_qpos = lay.qpos_leg[st]  # (n, j)
        self._stance_qvel = lay.qvel_leg[st]
        self._stance = stance
        order = np.concatenate(
            [lay.servo[st], lay.motor[st], lay.servo[sw], lay.motor[sw]], axis=1
        )  # (n, nu)
        self._to_actuators = np.argsort(order, axis=1)

    def controls(self, stance, target, target_rate):
        """Servo targets and feed-forward forces and their rates, ``(n, nu)`` each (controller module)."""
        s, g = self.spec, self.gait
        n, ar = self.n, self._arange
        nj, k, p = self._nj, self._knee, self._pitch
        kd_st, kd_sw = self._role_gains[0, :, 1], self._role_gains[1, :, 1]
        rows = ar[:, None]
        qpos, qvel = self.views.qpos, self.views.qvel
        got = self.views.sensordata[rows, self._gather]  # (n, 24)
        hip_st, foot_st, hip_sw, hipv_sw, foot_sw = (
            got[:, 6:9],
            got[:, 9:12],
            got[:, 12:15],
            got[:, 15:18],
            got[:, 18:21],
        )
        if self._oracle_height:  # the true height above the floor
            com_z, com_vz = got[:, 2], got[:, 5]
        else:  # the kinematic estimate: above the contact point, the sphere's lowest point
            com_z = got[:, 2] - (foot_st[:, 2] - self.foot_height)
            com_vz = got[:, 5] - got[:, 23]
        q_st = qpos[rows, self._stance_qpos]  # (n, j), a copy
        qd_st = qvel[rows, self._stance_qvel]
        values = np.empty((n, 4 * nj))  # [stance servo u, stance motor, swing servo u, swing motor]
        rates = np.zeros((n, 4 * nj))
        u_st, f_st, u_sw, f_sw = (values[:, i * nj : (i + 1) * nj] for i in range(4))

        # torso attitude
        if nj == 3:
            rot, pitch, roll = torso_attitude(qpos[:, 3:7])
            omega = _rotate(rot, qvel[:, 3:6])
        else:
            pitch, omega_y = qpos[:, 2], qvel[:, 2]

        # stance leg: COM height through the knee, torso attitude through the hip
        leg = foot_st - hip_st  # (n, 3) world
        cos_leg = np.maximum(-leg[:, 2] / np.sqrt(_dot(leg, leg)), 0.3)
        u_st[:] = q_st
        u_st[:, k] += (g.com_height - com_z) / cos_leg
        f_st[:, k] = self._supported_mass * s.gravity / cos_leg + kd_st[k] * (qd_st[:, k] - com_vz / cos_leg)
        u_st[:, p] += pitch
        prev = self._prev_swing_torque
        if nj == 3:
            f_st[:, p] = kd_st[p] * (qd_st[:, p] + omega[:, 1]) - prev[:, p]
            u_st[:, 0] += roll
            f_st[:, 0] = kd_st[0] * (qd_st[:, 0] + omega[:, 0]) - prev[:, 0]
        else:
            f_st[:, p] = kd_st[p] * (qd_st[:, p] + omega_y) - prev[:, p]
        rates[:, :nj] = qd_st  # the stance targets move with the joints

        # swing leg: inverse kinematics of the trajectory, in the torso frame (r_t = Rᵀ r)
        r, r_dot = target - hip_sw, target_rate - hipv_sw
        if nj == 3:
            r_t, r_dot_t = _rotate_back(rot, r), _rotate_back(rot, r_dot)
        else:  # R = rotation by the pitch about y
            c, sn = np.cos(pitch), np.sin(pitch)
            r_t, r_dot_t = r.copy(), r_dot.copy()
            r_t[:, 0], r_t[:, 2] = c * r[:, 0] - sn * r[:, 2], sn * r[:, 0] + c * r[:, 2]
            r_dot_t[:, 0], r_dot_t[:, 2] = (
                c * r_dot[:, 0] - sn * r_dot[:, 2],
                sn * r_dot[:, 0] + c * r_dot[:, 2],
            )
        roll_d, pitch_d, length_d, roll_rate, pitch_rate, length_rate = leg_ik(r_t, r_dot_t)
        actual = foot_sw - hip_sw
        u_leg = actual / np.sqrt(_dot(actual, actual))[:, None]  # (n, 3) world unit leg
        gravity_moment = s.leg_mass * s.gravity * self._leg_com
        u_sw[:, p] = pitch_d
        u_sw[:, k] = np.minimum(np.maximum(length_d - s.leg_length, s.knee_min), s.knee_max)
        f_sw[:, p] = kd_sw[p] * pitch_rate - gravity_moment * u_leg[:, 0]
        f_sw[:, k] = kd_sw[k] * length_rate + self._lower_mass * s.gravity * u_leg[:, 2]
        rates[:, 2 * nj + p], rates[:, 2 * nj + k] = pitch_rate, length_rate
        if nj == 3:
            u_sw[:, 0] = roll_d
            f_sw[:, 0] = kd_sw[0] * roll_rate + gravity_moment * u_leg[:, 1]
            rates[:, 2 * nj] = roll_rate
        order = self._to_actuators
        return values[rows, order], rates[rows, order]

    def after_chunk(self) -> None:
        """Keep the swing leg's servo and feed-forward torque of the last tick (the stance hip cancels it)."""
        force = self.views.actuator_force
        lay = self.layout
        sw = 1 - self._stance
        rows = self._arange[:, None]
        self._prev_swing_torque = force[rows, lay.servo[sw]] + force[rows, lay.motor[sw]]

    def upright(self, fall_tilt: float) -> NDArray[np.bool_]:
        qpos = self.views.qpos
        if self.variant == "3d":  # cos(tilt) = R₂₂ = 1 − 2(x² + y²) of the torso quaternion
            quat = qpos[:, 4:6]
            return 1.0 - 2.0 * _dot(quat, quat) >= np.cos(fall_tilt)
        return np.abs(qpos[:, 2]) <= fall_tilt

    def _initial_state(self, data, com_rel_stance, velocity):
        """qpos, qvel standing on the left foot with the COM at the given offset and velocity."""
        import mujoco as mj

        s, g, lay = self.spec, self.gait, self.layout
        model = lay.model
        d = self.axes
        torso = self.base_body
        half = s.hip_width / 2
        stance_y = half if d == 2 else 0.0
        feet = np.array([[0.0, stance_y, s.foot_radius], [0.0, -half if d == 2 else 0.0, s.foot_radius]])
        if d == 1:
            feet[:, 1] = 0.0
        target = np.zeros(3)
        target[:d] = com_rel_stance
        target[0] += feet[0, 0]
        target[1] += feet[0, 1] if d == 2 else 0.0
        target[2] = g.com_height
        root = np.array([target[0], target[1], g.com_height - 0.1])
        hips_y = np.array([half, -half])
        qpos = np.zeros(model.nq)
        for _ in range(8):
            qpos[:] = 0.0
            if d == 2:
                qpos[0:3] = root
                qpos[3] = 1.0
            else:
                qpos[0], qpos[1] = root[0], root[2] - (s.leg_length + s.foot_radius)
            for leg in (0, 1):
                hip = root + np.array([0.0, hips_y[leg], 0.0])
                r = feet[leg] - hip
                if d == 1:
                    r[1] = 0.0
                roll, pitch, length, *_ = leg_ik(r[None], np.zeros((1, 3)))
                joints = {"hip_roll": roll[0], "hip_pitch": pitch[0], "knee": length[0] - s.leg_length}
                for j, name in enumerate(lay.joints):
                    qpos[lay.qpos_leg[leg, j]] = joints[name]
            data.qpos[:] = qpos
            data.qvel[:] = 0.0
            mj.mj_kinematics(model, data)
            mj.mj_comPos(model, data)
            com = data.subtree_com[torso]
            err = target - com
            if d == 1:
                err[1] = 0.0
            root = root + err
        qvel = np.zeros(model.nv)
        lin = np.zeros(3)
        lin[:d] = velocity
        want = lin.copy()
        for _ in range(4):
            qvel[:] = 0.0
            if d == 2:
                qvel[0:3] = lin
            else:
                qvel[0], qvel[1] = lin[0], lin[2]
            for leg in (0, 1):
                hip = root + np.array([0.0, hips_y[leg], 0.0])
                r = feet[leg] - hip
                if d == 1:
                    r[1] = 0.0
                _, _, _, roll_rate, pitch_rate, length_rate = leg_ik(r[None], -lin[None])
                rates = {"hip_roll": roll_rate[0], "hip_pitch": pitch_rate[0], "knee": length_rate[0]}
                for j, name in enumerate(lay.joints):
                    qpos_rate = rates[name]
                    qvel[lay.qvel_leg[leg, j]] = qpos_rate
            data.qvel[:] = qvel
            mj.mj_forward(model, data)
            mj.mj_subtreeVel(model, data)
            lin = lin + (want - data.subtree_linvel[torso])
            if d == 1:
                lin[1] = 0.0
        return qpos, qvel
