"""Operational-space (task-space) tracking control for :class:`~.control.SimArm`.

The lecture/lab law in task coordinates x (planar arms: x, y, phi; spatial arms: position and,
with 6+ joints, orientation):

    xdd_cmd = xdd_d + kv (xd_d - xd) + kp (x_d - x)
    qdd     = J# (xdd_cmd - Jdot qd) + (I - J# J) (-kn qd)

with xd = J qd, J the task rows of the geometric Jacobian, Jdot qd its directional derivative
along qd (central difference), and J# = J^T (J J^T + lambda^2 I)^-1 the damped least-squares
inverse: lambda^2 = lambda_max^2 (1 - (sigma_min/eps)^2) when the smallest singular value
sigma_min drops below ``eps``, 0 otherwise (exact inverse away from singularities, bounded
joint accelerations near them). The last term damps self-motion of redundant arms.
For a double-integrator arm the task error e = x_d - x then obeys e'' + kv e' + kp e = 0
(critically damped for kv = 2 sqrt(kp)).

:class:`OperationalSpacePD` is a :class:`~.control.Controller`: ``SimArm(...,
controller=OperationalSpacePD(robot))``. Its setpoint is either a :data:`TaskSetpoint` (task
position, velocity, acceleration; a rotation matrix for spatial orientation) or a joint setpoint
``(q_d, qd_d, qdd_d)`` which it maps to the task space by forward kinematics, so a node that
streams joint commands can switch control mode without changing its messages
(:func:`make_controller`). Orientation errors: phi wrapped to (-pi, pi] for planar arms, the
rotation vector of R_d R^T for spatial ones.
"""

from collections import namedtuple

import numpy as np

from .control import Controller, JointPD, JointSetpoint, SimArm
from .errors import LimitError, PlanningError
from .kinematics.rotations import planar_angle, rotation_vector
from .task_space import controlled_rows

__all__ = ['TaskSetpoint', 'OperationalSpacePD', 'make_controller', 'CONTROL_MODES',
           'simulate_task_tracking', 'TrackingResult']

TaskSetpoint = namedtuple('TaskSetpoint', 'x xd xdd R')
TaskSetpoint.__doc__ = ('Task-space setpoint: x (m,) task position (planar: x, y, phi; spatial: '
                        'x, y, z), xd/xdd (m,) velocity/acceleration (spatial with orientation: '
                        'linear then angular), R (3x3) desired orientation for spatial arms '
                        'with orientation control, else None.')
TaskSetpoint.__new__.__defaults__ = (None,)

CONTROL_MODES = ('joint', 'operational')
"""``control_mode`` values of the sim_arm node (see :func:`make_controller`)."""


class OperationalSpacePD(Controller):
    """Task-space PD with feedforward through a damped Jacobian inverse (module docstring).

    Parameters
    ----------
    robot : kinematics.Robot
    kp, kv : scalar or (m,)
        Task gains (1/s^2, 1/s), m = number of task rows (3 for the planar lab arm).
    orientation : 'auto' | 'hold' | 'free'
        Whether orientation is a task coordinate ('auto': when the arm has the joints for it;
        see :func:`trajectory_planner.task_space.controlled_rows`).
    eps, lambda_max : float
        Singular-value threshold and maximum damping of the DLS inverse.
    kn : float, optional
        Null-space joint damping (1/s) for redundant arms; default mean(kv).
    """

    def __init__(self, robot, kp=400.0, kv=40.0, orientation='auto', eps=0.02,
                 lambda_max=0.05, kn=None):
        self.robot = robot
        self.rows, self.orientation = controlled_rows(robot, 'hold' if orientation == 'slerp'
                                                      else orientation)
        self.m = len(self.rows)
        self.planar = bool(getattr(robot, 'planar', False))
        self.kp, self.kv = kp, kv
        self.eps, self.lambda_max = float(eps), float(lambda_max)
        self.kn = kn
        self.last_lambda = 0.0

    # gains are validated when set (the sim_arm node assigns kp/kv on parameter changes)
    @property
    def kp(self):
        """Task position gain(s) (m,), 1/s^2."""
        return self._kp

    @kp.setter
    def kp(self, value):
        self._kp = self._gain(value, 'kp')

    @property
    def kv(self):
        """Task velocity gain(s) (m,), 1/s."""
        return self._kv

    @kv.setter
    def kv(self, value):
        self._kv = self._gain(value, 'kv')

    def _gain(self, value, name):
        g = np.asarray(value, dtype=float).ravel()
        if g.size == 1:
            g = np.full(self.m, float(g[0]))
        elif g.size == self.robot.n and g.size != self.m and np.allclose(g, g[0]):
            g = np.full(self.m, float(g[0]))
        if g.shape != (self.m,):
            raise LimitError(f'{name}: expected 1 or {self.m} task gains, got {g.size}')
        if not np.all(np.isfinite(g)) or np.any(g < 0):
            raise LimitError(f'{name}: gains must be finite and >= 0, got {g.tolist()}')
        return g

    # -- kinematics helpers -------------------------------------------------------------------
    def task_state(self, q, qd):
        """Task position x (m,), velocity xd (m,), pose T (4x4), task Jacobian (m, n)."""
        T, J = self.robot.fk_jacobian(q)
        Jt = J[self.rows]
        return self._x(T), Jt @ qd, T, Jt

    def _x(self, T):
        if self.planar:
            x = [T[0, 3], T[1, 3]]
            if self.m == 3:
                x.append(planar_angle(T))
            return np.array(x)
        return T[:3, 3].copy()

    def _jdot_qd(self, q, qd, Jt=None):
        """Jdot qd: directional derivative of the task Jacobian along qd, times qd (central
        difference; forward difference from a given Jt = J(q), step 1e-7 rad, when supplied)."""
        nrm = float(np.abs(qd).max())
        if nrm < 1e-12:
            return np.zeros(self.m)
        if Jt is not None:
            h = 1e-7 / nrm
            return (self.robot.jacobian(q + h * qd)[self.rows] - Jt) @ qd / h
        h = 1e-6 / nrm
        Jp = self.robot.jacobian(q + h * qd)[self.rows]
        Jm = self.robot.jacobian(q - h * qd)[self.rows]
        return (Jp - Jm) @ qd / (2 * h)

    def task_setpoint(self, q_d, qd_d=None, qdd_d=None):
        """The :data:`TaskSetpoint` of a joint setpoint: FK, J qd and J qdd + Jdot qd."""
        q_d = np.asarray(q_d, dtype=float)
        n = self.robot.n
        qd_d = np.zeros(n) if qd_d is None else np.asarray(qd_d, dtype=float)
        qdd_d = np.zeros(n) if qdd_d is None else np.asarray(qdd_d, dtype=float)
        T, J = self.robot.fk_jacobian(q_d)
        Jt = J[self.rows]
        R = T[:3, :3].copy() if (not self.planar and self.m == 6) else None
        return TaskSetpoint(self._x(T), Jt @ qd_d, Jt @ qdd_d + self._jdot_qd(q_d, qd_d, Jt), R)

    def dls_inverse(self, Jt):
        """J# = J^T (J J^T + lambda^2 I)^-1 with the adaptive damping (stores last_lambda).

        sigma_min >= 1/|J^+|_F, so the SVD is only computed when that bound is below ``eps``.
        """
        m, n = Jt.shape
        self.last_lambda = 0.0
        if m <= n:
            try:
                Jinv = np.linalg.inv(Jt) if m == n else Jt.T @ np.linalg.inv(Jt @ Jt.T)
                if 1.0 / np.sqrt((Jinv * Jinv).sum()) >= self.eps:
                    return Jinv
            except np.linalg.LinAlgError:
                pass
        s = np.linalg.svd(Jt, compute_uv=False)
        smin = float(s[-1]) if m <= n else 0.0
        lam2 = 0.0
        if smin < self.eps:
            lam2 = self.lambda_max ** 2 * (1.0 - (smin / self.eps) ** 2)
        self.last_lambda = float(np.sqrt(lam2))
        return Jt.T @ np.linalg.inv(Jt @ Jt.T + lam2 * np.eye(m))

    # -- Controller interface -----------------------------------------------------------------
    def command(self, state, setpoint):
        """Joint acceleration (n,) for the task-space law (module docstring)."""
        if not isinstance(setpoint, TaskSetpoint):
            setpoint = self.task_setpoint(*setpoint)
        q, qd = np.asarray(state.q, dtype=float), np.asarray(state.qd, dtype=float)
        x, xd, T, Jt = self.task_state(q, qd)
        e = np.asarray(setpoint.x, dtype=float) - x
        if self.planar and self.m == 3:
            e[2] = np.remainder(e[2] + np.pi, 2 * np.pi) - np.pi
        if self.m == 6:
            Rd = setpoint.R if setpoint.R is not None else T[:3, :3]
            e = np.concatenate([e[:3], rotation_vector(Rd @ T[:3, :3].T)])
        ed = np.asarray(setpoint.xd, dtype=float) - xd
        xdd_cmd = np.asarray(setpoint.xdd, dtype=float) + self.kv * ed + self.kp * e
        Jinv = self.dls_inverse(Jt)
        qdd = Jinv @ (xdd_cmd - self._jdot_qd(q, qd, Jt))
        if self.robot.n > self.m:
            kn = float(np.mean(self.kv)) if self.kn is None else float(self.kn)
            qdd = qdd + (np.eye(self.robot.n) - Jinv @ Jt) @ (-kn * qd)
        return qdd

    def hold_setpoint(self, state):
        """Hold the current joint position (a joint setpoint, mapped by FK when used)."""
        z = np.zeros_like(state.q)
        return JointSetpoint(np.asarray(state.q, dtype=float).copy(), z, z.copy())

    def check_setpoint(self, setpoint, n):
        """Accept a :data:`TaskSetpoint` (shapes checked) or a joint setpoint (q, qd, qdd)."""
        if isinstance(setpoint, TaskSetpoint):
            xs = []
            nx = 3 if self.m == 6 else self.m
            for name, v, size in (('x', setpoint.x, nx), ('xd', setpoint.xd, self.m),
                                  ('xdd', setpoint.xdd, self.m)):
                a = np.zeros(size) if v is None and name != 'x' else np.asarray(v, dtype=float)
                if a.shape != (size,) or not np.all(np.isfinite(a)):
                    raise PlanningError(f'task setpoint.{name}: expected {size} finite values, '
                                        f'got {np.size(v)}')
                xs.append(a)
            R = setpoint.R
            if R is not None:
                R = np.asarray(R, dtype=float)
                if R.shape != (3, 3) or not np.all(np.isfinite(R)):
                    raise PlanningError('task setpoint.R: expected a finite 3x3 rotation matrix')
            return TaskSetpoint(xs[0], xs[1], xs[2], R)
        return JointPD.check_setpoint(self, setpoint, n)


def make_controller(control_mode, robot=None, kp=400.0, kv=40.0, **kwargs):
    """The controller for a sim_arm ``control_mode``: 'joint' (JointPD, per-joint gains) or
    'operational' (:class:`OperationalSpacePD` on ``robot``, task gains). Both accept the node's
    joint setpoints (q_d, qd_d, qdd_d) unchanged."""
    if control_mode == 'joint':
        return JointPD(kp, kv)
    if control_mode == 'operational':
        if robot is None:
            raise PlanningError("control_mode 'operational' needs a robot (kinematics) to map "
                                "setpoints to the task space")
        return OperationalSpacePD(robot, kp, kv, **kwargs)
    raise PlanningError(f'control_mode: unknown value {control_mode!r}; expected one of: '
                        f'{", ".join(CONTROL_MODES)}')


TrackingResult = namedtuple('TrackingResult', 't q qd x_desired x_actual error rms max')
TrackingResult.__doc__ = ('Offline tracking run: times (N,), joint states (N, n), desired and '
                          'actual EE positions (N, 3), error norms (N,) (m), RMS and max (m).')


def simulate_task_tracking(plan, kp, kv, mode='operational', dt=1e-3, q0_offset=None,
                           limits=True):
    """Track a :class:`~.task_space.TaskPlan` offline with :class:`~.control.SimArm` at 1/dt Hz.

    ``mode='operational'`` feeds :data:`TaskSetpoint` from the Cartesian path itself (p, pd, pdd
    of the timed path; orientation of the plan's task); ``mode='joint'`` feeds the planned joint
    trajectory to a :class:`~.control.JointPD` with the same gains (the reference). The arm starts
    at the plan's first configuration plus ``q0_offset`` (rad). Returns a :data:`TrackingResult`
    of the EE position error |p_d - FK(q)| at every step.
    """
    robot, traj = plan.robot, plan.trajectory
    t = traj.t0 + np.arange(int(np.floor(traj.duration / dt + 1e-9)) + 1) * dt
    q_start = traj.position(traj.t0)
    q0 = q_start + (0.0 if q0_offset is None else np.asarray(q0_offset, dtype=float))
    if mode == 'operational':
        ctrl = OperationalSpacePD(robot, kp, kv, orientation=plan.task.orientation)
    elif mode == 'joint':
        ctrl = JointPD(kp, kv)
    else:
        raise PlanningError(f'mode: expected operational or joint, got {mode!r}')
    lim = robot.limits if limits else None
    arm = SimArm(robot.n, dt, position_limits=None if lim is None else lim.position,
                 velocity_limits=None if lim is None else lim.velocity,
                 acceleration_limits=None if lim is None else lim.acceleration,
                 q0=q0, controller=ctrl)
    p, pd, pdd = plan.ee_desired_state(t)
    task = plan.task
    if mode == 'operational':
        pos = task.pos
        o = task.orientation_target(np.clip(plan.law.position(t)[:, 0], 0, plan.path.length))
        sd = plan.law.velocity(t)[:, 0]
        sdd = plan.law.acceleration(t)[:, 0]
        X, XD, XDD = p[:, pos], pd[:, pos], pdd[:, pos]
        R = None
        if task.orientation != 'free':
            if task.planar:
                X = np.column_stack([X, o])
                XD = np.column_stack([XD, task.rate_rot[0] * sd])
                XDD = np.column_stack([XDD, task.rate_rot[0] * sdd])
            else:
                R = o
                XD = np.column_stack([XD, np.outer(sd, task.rate_rot)])
                XDD = np.column_stack([XDD, np.outer(sdd, task.rate_rot)])
        setpoints = [TaskSetpoint(X[k], XD[k], XDD[k], None if R is None else R[k])
                     for k in range(t.size)]
    else:
        ref = traj.sample_at(t)
        setpoints = [JointSetpoint(ref.q[k], ref.qd[k], ref.qdd[k]) for k in range(t.size)]
    Q = np.empty((t.size, robot.n))
    QD = np.empty_like(Q)
    Q[0], QD[0] = arm.q, arm.qd
    for k in range(t.size - 1):
        arm.command(setpoints[k])
        arm.step()
        Q[k + 1], QD[k + 1] = arm.q, arm.qd
    xa = robot.fk_batch(Q)[:, :3, 3]
    err = np.linalg.norm(xa - p, axis=1)
    return TrackingResult(t, Q, QD, p, xa, err, float(np.sqrt(np.mean(err ** 2))),
                          float(err.max()))
