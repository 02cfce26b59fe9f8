"""Motion: the differential-drive base controller and mink differential IK for the arm.

The IK is mink's velocity QP: a FrameTask on the hand site, a PostureTask that keeps
the arm near its home posture, ConfigurationLimit and the URDF velocity limits, solved
with daqp at the control rate (100 Hz). Two modes:

* arm only: every non-arm dof (base, door, lever, fingers) is frozen with a
  DofFreezingTask passed as an equality constraint;
* whole body: the base's planar dofs join in, with the differential drive's
  no-sideways constraint ``-sin(yaw) vx + cos(yaw) vy = 0`` as a second equality
  (:class:`NoSidewaysTask`), and CollisionAvoidanceLimit keeps the arm links and the
  base's hull off the door leaf. On entering whole-body mode the posture target
  becomes the arm's posture at that moment (home again in arm-only mode), and a
  DampingTask makes base velocity costlier than arm velocity: the base moves only as
  far as the hand's path needs (see :meth:`ArmIK._switch_posture`). The hand's turn
  about its own x axis, the bar between its pads, weighs ``BAR_ROLL_COST`` instead
  of the orientation cost (see :meth:`ArmIK._switch_posture`).

Arm only, on request (``avoid``), the arm's links keep off the leaves and the doorways'
frames (or the leaves alone: ``avoid="leaves"``) by rows bounded per tick as a displacement
(:func:`_arm_collision_rows`), not by mink's CollisionAvoidanceLimit bound.
"""

from __future__ import annotations

import math

import daqp
import numpy as np

import mink
import mujoco
from mink.constants import dof_width
from mink.limits.collision_avoidance_limit import compute_contact_normal_jacobian

from .robot import (
    ARM_JOINTS,
    BASE_BODY,
    BASE_JOINTS,
    HAND_SITE,
    MAX_BASE_ACCEL,
    MAX_BASE_BRAKE,
    MAX_BASE_SPEED,
    MAX_BASE_YAW_ACCEL,
    MAX_BASE_YAW_BRAKE,
    MAX_BASE_YAW_RATE,
    ur10_limits,
)


# Whole-body velocity cost on the base dofs (see ArmIK). On the random rooms' pull doors
# (mission, 10 doors): 0.2-0.3 peaks 21-36 N; 0.1 up to 57 N (the base jitters against
# the rigid door); 0.03 and 1.0 trip the force limit on some (a base too free, or one
# that barely moves and leaves the arm stretched).
BASE_DAMPING = 0.2

ORIENTATION_COST = 0.5  # the hand task's weight on each axis of its rotation error (per rad, against 1 per m)
# Whole body (a hand holding a door's bar): the weight on the hand's turn about its x axis,
# the bar's axis between the pads. The pads let a round bar roll in them, and that turn is
# the one the UR10 loses at its wrist singularity (wrist 2 at 0 or pi), which the pull of a
# door sweeps through near 70-80 deg: at the full weight the QP held the hand's roll by
# swinging the shoulder, the elbow and the base, and the force limit tripped (9 right-hinged
# pulls of a clean 1000, at 76-86 deg). At 0.05 the same doors open.
BAR_ROLL_COST = 0.05


def _dofs(model: mujoco.MjModel, joints) -> list[int]:
    out = []
    for name in joints:
        jid = model.joint(name).id
        adr = model.jnt_dofadr[jid]
        out.extend(range(adr, adr + dof_width(model.jnt_type[jid])))
    return out


class NoSidewaysTask(mink.Task):
    """Equality ``n_lat . (vx, vy) = 0``: the base moves only along its heading."""

    def __init__(self, model: mujoco.MjModel):
        super().__init__(cost=np.ones(1), gain=1.0)
        self._x, self._y = _dofs(model, BASE_JOINTS[:2])
        self._yaw_qpos = model.jnt_qposadr[model.joint(BASE_JOINTS[2]).id]
        self._nv = model.nv

    def compute_error(self, configuration: mink.Configuration) -> np.ndarray:
        return np.zeros(1)

    def compute_jacobian(self, configuration: mink.Configuration) -> np.ndarray:
        yaw = configuration.q[self._yaw_qpos]
        jac = np.zeros((1, self._nv))
        jac[0, self._x], jac[0, self._y] = -np.sin(yaw), np.cos(yaw)
        return jac


class _ReducedQP:
    """What :meth:`ArmIK.solve` needs of the dofs that move in one mode (all hinges or
    slides, so that q - q_target is the posture error): their indices, qpos addresses,
    the constant diagonal of H (posture and base-damping costs squared, plus the global
    damping), and their limits (infinite where a joint has none)."""

    def __init__(self, model, dofs, posture_cost, base_cost, damping, config_limit, velocity_limit):
        self.dofs = np.array(dofs)
        joints = model.dof_jntid[self.dofs]
        assert np.isin(model.jnt_type[joints], (mujoco.mjtJoint.mjJNT_HINGE.value, mujoco.mjtJoint.mjJNT_SLIDE.value)).all()
        self.qpos = model.jnt_qposadr[joints]
        self.posture_cost2 = posture_cost[self.dofs] ** 2
        self.diag = self.posture_cost2 + base_cost[self.dofs] ** 2 + damping
        limited = np.isin(self.dofs, config_limit.indices)
        self.q_min = np.where(limited, config_limit.lower[self.qpos], -np.inf)
        self.q_max = np.where(limited, config_limit.upper[self.qpos], np.inf)
        v_max = dict(zip(velocity_limit.indices.tolist(), velocity_limit.limit.tolist()))
        self.v_max = np.array([v_max[d] for d in self.dofs.tolist()])  # every moving dof has one
        self.no_rows = np.zeros((0, len(self.dofs)))
        self.box_sense = np.zeros(len(self.dofs), dtype=np.intc)
        self._speed_bounds: tuple | None = None  # (dt, v_max dt, -v_max dt)

    def speed_bounds(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(v_max dt, -v_max dt), kept for the last dt (the control rate's)."""
        if self._speed_bounds is None or self._speed_bounds[0] != dt:
            self._speed_bounds = (dt, self.v_max * dt, -self.v_max * dt)
        return self._speed_bounds[1], self._speed_bounds[2]


ARM_AVOID_GAIN = 0.3  # of the gap to the minimum distance a link may close per control tick


def _arm_collision_rows(limit: mink.CollisionAvoidanceLimit, cfg: mink.Configuration) -> tuple[np.ndarray, np.ndarray]:
    """The arm-only IK's collision rows ``G dq <= h``, ``dq`` the joints' displacement over the
    tick: a link may close ``ARM_AVOID_GAIN`` of its gap to the minimum distance, and one
    inside it must open it by that share. mink's own bound (``gain (d - d_min) / dt``) is a
    rate beside a displacement: at 100 Hz it bounds nothing until the link is within a
    hundredth of a millimetre of the minimum distance, and then it only stops the approach;
    a leaf that closes onto a link, or a base that carries the shoulder towards the leaf,
    then drove the link into it (the upper arm met a 0.73 m push door's leaf while the base
    drove through: open_and_pass seed 71, episode 9)."""
    model, data = limit.model, cfg.data
    n = limit.max_num_contacts
    h = np.full(n, np.inf)
    G = np.zeros((n, model.nv))
    fromto, normal = np.empty(6), np.empty(3)
    jac1, jac2 = np.empty((3, model.nv)), np.empty((3, model.nv))
    for idx, (g1, g2) in enumerate(limit.geom_id_pairs):
        d = mujoco.mj_geomDistance(model, data, g1, g2, limit.collision_detection_distance, fromto)
        if abs(d - limit.collision_detection_distance) < 1e-12:
            continue
        row = compute_contact_normal_jacobian(model, data, g1, g2, fromto, normal, jac1, jac2)
        h[idx] = ARM_AVOID_GAIN * (d - limit.minimum_distance_from_collisions)
        G[idx] = (-1.0 if d >= 0 else 1.0) * row
    return G, h


class _ArmAvoidLimit(mink.Limit):
    """:func:`_arm_collision_rows` as a mink limit (for :meth:`ArmIK.solve_mink`)."""

    def __init__(self, limit: mink.CollisionAvoidanceLimit):
        self.limit = limit

    def compute_qp_inequalities(self, configuration: mink.Configuration, dt: float) -> mink.Constraint:
        G, h = _arm_collision_rows(self.limit, configuration)
        return mink.Constraint(G=G, h=h)


class ArmIK:
    """Differential IK for the hand, arm-only or whole-body (see module docstring)."""

    def __init__(self, model: mujoco.MjModel, door_geoms: list[str] = (), arm_geoms: list[str] = (),
                 frame_geoms: list[str] = ()):
        self.model = model
        self.configuration = mink.Configuration(model)
        self.hand_task = mink.FrameTask(HAND_SITE, "site", position_cost=1.0, orientation_cost=ORIENTATION_COST,
                                        lm_damping=1e-2)
        # Posture regularises the arm only: a posture cost on the base would pull it back
        # to where the episode started, and the passive dofs are frozen anyway.
        posture_cost = np.zeros(model.nv)
        posture_cost[_dofs(model, ARM_JOINTS)] = 1e-2
        self.posture_task = mink.PostureTask(model, cost=posture_cost)
        limits = ur10_limits()
        velocities = dict(zip(ARM_JOINTS, limits.velocity))
        velocities.update({BASE_JOINTS[0]: MAX_BASE_SPEED, BASE_JOINTS[1]: MAX_BASE_SPEED, BASE_JOINTS[2]: MAX_BASE_YAW_RATE})
        self.limits = [mink.ConfigurationLimit(model), mink.VelocityLimit(model, velocities)]
        self.collision_limit = self.arm_collision_limit = self.arm_leaf_limit = None
        if door_geoms and arm_geoms:
            # The base's hull against the leaf too: a whole-body base is free to drive into
            # the swing of a pulled leaf (it met the leaf at 94 deg, 120 N). Not against the
            # casing or walls: mink drops pairs of a body and its parent, and the base's
            # parent is the world, which holds them.
            base_body = model.body(BASE_BODY).id
            base_geoms = [i for i in range(model.ngeom) if model.geom_bodyid[i] == base_body and model.geom_contype[i]]
            self.collision_limit = mink.CollisionAvoidanceLimit(
                model,
                geom_pairs=[(list(arm_geoms) + base_geoms, list(door_geoms))],
                minimum_distance_from_collisions=0.02,
                collision_detection_distance=0.15,
            )
            # Arm only, on request (solve(avoid=True)): the arm's links alone (the base's
            # rows would have no arm columns to answer with), against the leaves and the
            # doorways' walls and casings (``frame_geoms``): reaching through a narrow doorway
            # for a leaf's face, the forearm and wrist pressed on the wall beside it and shoved
            # the base into the other side (ajar campaign seed 317, episode 21).
            def arm_limit(geoms):
                return mink.CollisionAvoidanceLimit(model, geom_pairs=[(list(arm_geoms), list(geoms))],
                                                    minimum_distance_from_collisions=0.02,
                                                    collision_detection_distance=0.15)

            self.arm_collision_limit = arm_limit(list(door_geoms) + list(frame_geoms))
            # solve(avoid="leaves"): the leaves only. Holding a narrow push door's leaf while the
            # base passed, the arm swung its shoulder past a singularity; the casing's rows
            # stopped the forearm 2 cm off it, and the hand was wrenched on the lever (86 N,
            # open_and_pass seed 113, episode 3). Without them the arm swung past, touching
            # nothing but the lever.
            self.arm_leaf_limit = arm_limit(door_geoms)
        arm = set(_dofs(model, ARM_JOINTS))
        base = set(_dofs(model, BASE_JOINTS))
        self.arm_dofs = sorted(arm)
        self.base_dofs = sorted(base)
        self.arm_qpos = np.array([model.jnt_qposadr[model.joint(n).id] for n in ARM_JOINTS])
        self._freeze_arm_only = mink.DofFreezingTask(model, sorted(set(range(model.nv)) - arm))
        self._freeze_whole_body = mink.DofFreezingTask(model, sorted(set(range(model.nv)) - arm - base))
        self._no_sideways = NoSidewaysTask(model)
        # Whole body: a velocity cost on the base's planar dofs (against the arm's posture
        # cost 1e-2), so that the arm makes the quick corrections and the base, slow to
        # accelerate, carries the hand over the long run.
        base_cost = np.zeros(model.nv)
        base_cost[self.base_dofs] = BASE_DAMPING
        self._base_damping = mink.DampingTask(model, cost=base_cost)
        self._posture_home = None
        self._whole_body_since = None
        self._roll_free = np.array([BAR_ROLL_COST, ORIENTATION_COST, ORIENTATION_COST])
        self._orientation_whole_body: bool | None = None  # the mode the hand task's orientation cost is set for
        # Passive joints can sit a hair outside their range; ConfigurationLimit would make
        # the QP infeasible, so clip them before each solve.
        scalar = np.isin(model.jnt_type, (mujoco.mjtJoint.mjJNT_HINGE.value, mujoco.mjtJoint.mjJNT_SLIDE.value))
        clipped = np.nonzero(scalar & model.jnt_limited.astype(bool))[0]
        self._clip_qpos = model.jnt_qposadr[clipped]
        self._clip_lo = model.jnt_range[clipped, 0] + 1e-6
        self._clip_hi = model.jnt_range[clipped, 1] - 1e-6
        # The reduced QP of solve(), per mode: its dofs and their costs, limits, qpos.
        config_limit, velocity_limit = self.limits
        self._config_gain = config_limit.gain
        damping = 1e-3  # solve_ik's Levenberg-Marquardt damping, on every dof
        self._qp_arm = _ReducedQP(model, self.arm_dofs, posture_cost, np.zeros(model.nv), damping, config_limit,
                                  velocity_limit)
        self._qp_whole_body = _ReducedQP(model, sorted(arm | base), posture_cost, base_cost, damping, config_limit,
                                         velocity_limit)
        dofs = self._qp_whole_body.dofs.tolist()  # where the base's x and y dofs sit among them
        self._qp_whole_body.base_x = dofs.index(self._no_sideways._x)
        self._qp_whole_body.base_y = dofs.index(self._no_sideways._y)

    def set_posture(self, q: np.ndarray) -> None:
        self._posture_home = np.array(q, dtype=float)
        self.posture_task.set_target(q)
        self._whole_body_since = None

    def state(self) -> tuple:
        """What the solver carries from one solve to the next (its posture targets)."""
        since = None if self._whole_body_since is None else self._whole_body_since.copy()
        return self._posture_home.copy(), since

    def set_state(self, state: tuple) -> None:
        home, since = state
        self.set_posture(home)
        if since is not None:
            self._whole_body_since = since.copy()
            self.posture_task.set_target(since)

    def _arm_limit(self, avoid: bool | str):
        """The arm-only collision limit for ``avoid``: True, the leaves and the doorways'
        walls and casings; ``"leaves"``, the leaves alone; False, none."""
        return self.arm_leaf_limit if avoid == "leaves" else self.arm_collision_limit if avoid else None

    def solve(self, q: np.ndarray, T_world_hand: np.ndarray, dt: float, whole_body: bool,
              avoid: bool | str = False) -> np.ndarray:
        """Joint velocity (nv,) that moves the hand towards ``T_world_hand`` over ``dt`` s.

        The QP of :meth:`solve_mink` on the moving dofs only (module docstring):
        ``min 1/2 x'Hx + c'x`` over the displacement ``x`` of the arm (and base) dofs,
        ``H = W'W + (damping + mu) I``, ``c = -W'e`` with the stacked cost-weighted task
        Jacobians ``W`` and errors ``e`` (hand, posture, base damping), ``mu`` the hand
        task's Levenberg-Marquardt term; bounds ``max(-v_max dt, -g (q - q_min)) <= x
        <= min(v_max dt, g (q_max - q))`` (g = 0.95); collision rows ``G x <= h`` (whole
        body: arm and base against the leaves; arm only with ``avoid``: the arm's links,
        :meth:`_arm_limit`);
        whole body: the no-sideways row ``a x = 0``."""
        q = self._clip(q)
        cfg = self.configuration
        cfg.data.qpos[:] = q
        # mj_kinematics + mj_comPos is all the tasks and limits read (Configuration.update
        # also builds the equality constraints, which none of them use).
        mujoco.mj_kinematics(self.model, cfg.data)
        mujoco.mj_comPos(self.model, cfg.data)
        self._set_hand_target(T_world_hand)
        self._switch_posture(q, whole_body)
        qp = self._qp_whole_body if whole_body else self._qp_arm
        W_hand, e_hand, mu = self.hand_task.compute_qp_residual(cfg)
        W = W_hand[:, qp.dofs]
        H = W.T @ W
        H.flat[:: len(qp.dofs) + 1] += qp.diag + mu
        qd = q[qp.qpos]
        # Posture: W = diag(cost) and e = -(q - q_target) on the arm's dofs (hinges).
        c = qp.posture_cost2 * (qd - self.posture_task.target_q[qp.qpos]) - e_hand @ W
        gain = self._config_gain  # unlimited dofs have infinite q_min/q_max
        v_upper, v_lower = qp.speed_bounds(dt)
        upper = np.minimum(v_upper, gain * (qp.q_max - qd))
        lower = np.maximum(v_lower, -gain * (qd - qp.q_min))
        rows, row_upper = [], []
        n_collision = 0
        limit = self.collision_limit if whole_body else self._arm_limit(avoid)
        if limit is not None:
            G, h = limit.compute_qp_inequalities(cfg, dt) if whole_body else _arm_collision_rows(limit, cfg)
            active = np.isfinite(h)  # the pairs out of range give no row
            if active.any():
                rows.append(G[active][:, qp.dofs])
                row_upper.append(h[active])
                n_collision = int(active.sum())
        if whole_body:  # NoSidewaysTask.compute_jacobian's row, on the moving dofs only
            yaw = q[self._no_sideways._yaw_qpos]
            row = np.zeros((1, len(qp.dofs)))
            row[0, qp.base_x], row[0, qp.base_y] = -np.sin(yaw), np.cos(yaw)
            rows.append(row)
            row_upper.append(np.zeros(1))
        if not rows:
            x, _, exitflag, _ = daqp.solve(H, c, qp.no_rows, upper, lower, qp.box_sense)
        else:
            A = np.vstack(rows)
            bupper = np.concatenate([upper] + row_upper)
            blower = np.concatenate([lower, np.full(A.shape[0], -1e30)])
            sense = np.zeros(len(bupper), dtype=np.intc)
            if whole_body:
                sense[-1] = 5  # daqp: the no-sideways row is an equality (as qpsolvers passes one)
            x, _, exitflag, _ = daqp.solve(H, c, A, bupper, blower, sense)
        if exitflag <= 0 and n_collision and not whole_body:
            # Pushed away from a link that the leaf (or the base under the arm) brought inside
            # the minimum distance, faster than the joints' speed limits allow: no push, only
            # no nearer (mink's own bound there).
            bupper[len(upper):len(upper) + n_collision] = np.maximum(h[active], 0.0)
            x, _, exitflag, _ = daqp.solve(H, c, A, bupper, blower, sense)
        if exitflag <= 0:
            raise mink.NoSolutionFound("daqp")
        v = np.zeros(self.model.nv)
        v[qp.dofs] = x / dt
        return v

    def _set_hand_target(self, T_world_hand: np.ndarray) -> None:
        # mink.SE3.from_matrix without its copies: the quaternion (wxyz) from mju_mat2Quat.
        wxyz_xyz = np.empty(7)
        mujoco.mju_mat2Quat(wxyz_xyz[:4], np.ascontiguousarray(T_world_hand[:3, :3]).ravel())
        wxyz_xyz[4:] = T_world_hand[:3, 3]
        self.hand_task.transform_target_to_world = mink.SE3(wxyz_xyz=wxyz_xyz)

    def solve_mink(self, q: np.ndarray, T_world_hand: np.ndarray, dt: float, whole_body: bool,
                   avoid: bool | str = False) -> np.ndarray:
        """:meth:`solve` as :func:`mink.solve_ik` poses and solves it, on all ``nv`` dofs
        with the frozen ones held by equality rows (the reference the tests compare with)."""
        q = self._clip(q)
        self.configuration.update(q)
        self.hand_task.set_target(mink.SE3.from_matrix(T_world_hand))
        self._switch_posture(q, whole_body)
        constraints = [self._freeze_whole_body, self._no_sideways] if whole_body else [self._freeze_arm_only]
        limits = list(self.limits)
        tasks = [self.hand_task, self.posture_task]
        if whole_body:
            tasks.append(self._base_damping)
            if self.collision_limit is not None:
                limits.append(self.collision_limit)
        elif (arm_limit := self._arm_limit(avoid)) is not None:
            limits.append(_ArmAvoidLimit(arm_limit))
        return mink.solve_ik(
            self.configuration,
            tasks,
            dt,
            solver="daqp",
            damping=1e-3,
            limits=limits,
            constraints=constraints,
        )

    keep_posture = False  # set while a hand controller that dropped to arm only runs: no pull towards home

    def _switch_posture(self, q: np.ndarray, whole_body: bool) -> None:
        """Whole body: the posture target is the arm's posture when whole-body motion
        began, not home. Against home, the arm at a grasp is far from its target and the
        free base is the cheap way to close the gap: the base swung round at the first
        tick. Against its own start posture the arm has no reason to move but the hand
        task, and the base damping makes the base move only as the hand's path needs.
        Arm only: back to the home posture set by :meth:`set_posture`."""
        if whole_body and self._whole_body_since is None:
            self._whole_body_since = q.copy()
            self.posture_task.set_target(q)
        elif not whole_body and self._whole_body_since is not None and not self.keep_posture:
            self._whole_body_since = None
            self.posture_task.set_target(self._posture_home)
        if bool(whole_body) is not self._orientation_whole_body:  # mink validates the cost on each call: set it on a change
            self.hand_task.set_orientation_cost(self._roll_free if whole_body else ORIENTATION_COST)
            self._orientation_whole_body = bool(whole_body)

    def _clip(self, q: np.ndarray) -> np.ndarray:
        q = q.copy()
        q[self._clip_qpos] = np.minimum(np.maximum(q[self._clip_qpos], self._clip_lo), self._clip_hi)
        return q


class BaseController:
    """Turns a (v, omega) command into velocity set-points of the planar base joints.

    Speed and acceleration are limited to the MiR200's; the set-point always lies along
    the current heading, so the base never asks for sideways motion.
    """

    def __init__(self):
        self.v_cmd = 0.0
        self.omega_cmd = 0.0
        self.v = 0.0
        self.omega = 0.0
        self.braking = False  # a protective stop: to rest at MAX_BASE_BRAKE (see halt)

    def command(self, v: float, omega: float) -> None:
        # Plain floats, as in update(): np.clip on a scalar costs more than the rest of a control step.
        self.braking = False
        self.v_cmd = min(MAX_BASE_SPEED, max(-MAX_BASE_SPEED, float(v)))
        self.omega_cmd = min(MAX_BASE_YAW_RATE, max(-MAX_BASE_YAW_RATE, float(omega)))

    def update(self, yaw: float, dt: float) -> tuple[float, float, float]:
        """World-frame set-points (vx, vy, omega) after ``dt`` s of ramping."""
        # Plain floats: this runs every physics step, where numpy's scalar calls dominate.
        dv, dw = MAX_BASE_ACCEL * dt, MAX_BASE_YAW_ACCEL * dt
        if self.braking:
            dv, dw = MAX_BASE_BRAKE * dt, MAX_BASE_YAW_BRAKE * dt
        self.v += min(dv, max(-dv, self.v_cmd - self.v))
        self.omega += min(dw, max(-dw, self.omega_cmd - self.omega))
        return self.v * math.cos(yaw), self.v * math.sin(yaw), self.omega

    def halt(self, brake: bool = False) -> None:
        """Stop: at the ramp's rate, or with ``brake`` as a protective stop does, harder."""
        self.v_cmd = self.omega_cmd = 0.0
        self.braking = brake
