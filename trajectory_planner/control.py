"""Simulated arm: a double integrator per joint driven by a pluggable controller.

The arm's state is ``q, qd, qdd`` (rad or m, per second, per second squared), one entry per joint.
Each :meth:`SimArm.step` asks the controller for a commanded acceleration, enforces the joint
limits on it, and integrates one period ``dt`` exactly (zero-order hold on the acceleration):

    q  <- q + qd dt + qdd dt^2 / 2
    qd <- qd + qdd dt

Limits are enforced in this order of priority (acceleration is never exceeded):

1. acceleration: ``|qdd| <= amax``;
2. velocity: ``|qd| <= vmax`` after the step;
3. position: a braking envelope ``|qd| <~ sqrt(2 amax d)`` towards a position limit at distance
   ``d`` (its exact discrete form, :meth:`SimArm._envelope`), so the joint can always stop within
   ``amax``; a step that would still cross a limit ends on the limit at rest.

Every step returns the per-joint bits of the limits that changed the command
(:data:`POSITION_LIMIT`, :data:`VELOCITY_LIMIT`, :data:`ACCELERATION_LIMIT`).

Controllers are strategy objects (:class:`Controller`): ``command(state, setpoint) -> qdd`` and
``hold_setpoint(state)``. :class:`JointPD` is the lecture's joint-space tracking law
``qdd = qdd_d + kv (qd_d - qd) + kp (q_d - q)``. An operational-space controller plugs in the same
way: its setpoint is a task-space target and its ``command`` maps
``xdd = xdd_d + kv (xd_d - xd) + kp (x_d - x)`` through a damped Jacobian pseudo-inverse
(see :class:`Controller`).
"""

from collections import namedtuple

import numpy as np

from .errors import LimitError, PlanningError
from .limits import as_limit, as_vector, position_violation

POSITION_LIMIT = 1
VELOCITY_LIMIT = 2
ACCELERATION_LIMIT = 4
_LIMIT_NAMES = ((POSITION_LIMIT, 'position'), (VELOCITY_LIMIT, 'velocity'),
                (ACCELERATION_LIMIT, 'acceleration'))

ArmState = namedtuple('ArmState', 't q qd qdd')
ArmState.__doc__ = 'Arm state at time t (s): q, qd, qdd arrays of shape (n,).'

JointSetpoint = namedtuple('JointSetpoint', 'q qd qdd')
JointSetpoint.__doc__ = 'Desired joint position, velocity and acceleration, arrays of shape (n,).'

StepResult = namedtuple('StepResult', 'flags mode stopped fault')
StepResult.__doc__ = ('Outcome of one step: per-joint limit bits (n,) uint8, the mode after the '
                      'step, True on the step where a deceleration reached rest, and on the step '
                      'where the controller failed (raised or returned a non-finite '
                      'acceleration) a message, else None. After a failure the arm brakes to '
                      'rest and stays there without calling the controller until the next '
                      'command(), set_controller() or reset() (SimArm.fault holds the message).')

TRACK, DECELERATE, REST = 'track', 'decelerate', 'rest'


def describe_limits(flags, joint_names):
    """Human-readable list of the limits in ``flags``: ``'joint2: velocity, acceleration'``."""
    parts = []
    for name, f in zip(joint_names, np.asarray(flags).tolist()):
        which = [label for bit, label in _LIMIT_NAMES if f & bit]
        if which:
            parts.append(f'{name}: {", ".join(which)}')
    return '; '.join(parts)


def critically_damped_gains(omega):
    """Gains (kp, kv) = (omega^2, 2 omega): critically damped error response (omega in rad/s)."""
    omega = np.asarray(omega, dtype=float)
    if not np.all(np.isfinite(omega)) or np.any(omega <= 0):
        raise LimitError(f'omega: must be positive and finite, got {omega}')
    return omega ** 2, 2.0 * omega


def _state(value, n, name):
    """A finite state vector (zeros when None), copied."""
    return np.zeros(n) if value is None else as_vector(value, n, name, LimitError).copy()


class Controller:
    """Strategy interface of the arm's control law.

    Subclasses implement

    * ``command(state, setpoint) -> qdd`` (n,): the commanded joint acceleration for the
      :data:`ArmState` ``state`` and the controller's own setpoint type;
    * ``hold_setpoint(state)``: a setpoint that keeps the arm at rest where it is (used after a
      deceleration and by :meth:`SimArm.reset`);
    * ``check_setpoint(setpoint, n)`` (optional): raise :class:`PlanningError` for a bad setpoint.

    An operational-space controller keeps a robot (``fk``, ``jacobian``) and, with
    ``J# = J^T (J J^T + lambda^2 I)^-1``, returns ``qdd = J# (xdd_cmd - Jd qd)``.
    """

    def command(self, state, setpoint):
        """Commanded joint acceleration (n,) for ``state`` and ``setpoint``."""
        raise NotImplementedError

    def hold_setpoint(self, state):
        """A setpoint that holds the arm at rest at ``state.q``."""
        raise NotImplementedError

    def check_setpoint(self, setpoint, n):
        """Validate ``setpoint`` for an n-joint arm; returns it (possibly normalized)."""
        return setpoint


class JointPD(Controller):
    """Joint-space tracking: ``qdd = qdd_d + kv (qd_d - qd) + kp (q_d - q)``, per-joint gains.

    ``kp`` in 1/s^2 and ``kv`` in 1/s, scalars or (n,) arrays. The error e = q_d - q then obeys
    ``e'' + kv e' + kp e = 0``: critically damped for ``kv = 2 sqrt(kp)``.
    """

    def __init__(self, kp=400.0, kv=40.0):
        self.kp = np.asarray(kp, dtype=float)
        self.kv = np.asarray(kv, dtype=float)
        for name, g in (('kp', self.kp), ('kv', self.kv)):
            if not np.all(np.isfinite(g)) or np.any(g < 0):
                raise LimitError(f'{name}: gains must be finite and >= 0, got {g.tolist()}')

    def command(self, state, setpoint):
        """Return ``qdd_d + kv (qd_d - qd) + kp (q_d - q)``."""
        q_d, qd_d, qdd_d = setpoint
        return qdd_d + self.kv * (qd_d - state.qd) + self.kp * (q_d - state.q)

    def hold_setpoint(self, state):
        """Hold ``state.q`` with zero velocity and acceleration."""
        z = np.zeros_like(state.q)
        return JointSetpoint(state.q.copy(), z, z.copy())

    def check_setpoint(self, setpoint, n):
        """Return a :data:`JointSetpoint` of float arrays; qd/qdd default to zero."""
        q, qd, qdd = setpoint
        out = []
        for name, v in (('positions', q), ('velocities', qd), ('accelerations', qdd)):
            if v is None:
                if name == 'positions':
                    raise PlanningError('setpoint: positions are required')
                out.append(np.zeros(n))
                continue
            a = np.asarray(v, dtype=float)
            if a.shape != (n,):
                raise PlanningError(f'setpoint.{name}: expected {n} values, got {a.size}')
            if not np.all(np.isfinite(a)):
                j = int(np.argmax(~np.isfinite(a)))
                raise PlanningError(f'setpoint.{name}[{j}]: not finite ({a[j]})')
            out.append(a)
        return JointSetpoint(*out)


class SimArm:
    """An n-joint arm integrated at period ``dt`` under a :class:`Controller`.

    Parameters
    ----------
    n : int
        Number of joints.
    dt : float
        Integration period (s).
    position_limits : (n, 2) array, optional
        Lower/upper position limits; None = unbounded.
    velocity_limits, acceleration_limits : scalar or (n,), optional
        Symmetric limits (> 0); None = unbounded (then no braking envelope either).
    q0, qd0 : (n,), optional
        Initial state (zeros by default). It must lie within the limits.
    controller : Controller, optional
        Defaults to ``JointPD()``.

    Modes: ``'track'`` follows the setpoint given to :meth:`command`; ``'decelerate'`` brakes at
    the acceleration limit until every joint is at rest, then switches to ``'rest'``, which holds
    the rest position with the controller.
    """

    def __init__(self, n, dt=1e-3, position_limits=None, velocity_limits=None,
                 acceleration_limits=None, q0=None, qd0=None, controller=None):
        self.n = int(n)
        if self.n < 1:
            raise LimitError(f'n: need at least one joint, got {n}')
        if not (np.isfinite(dt) and dt > 0):
            raise LimitError(f'dt: must be a positive number of seconds, got {dt}')
        self.dt = float(dt)
        inf = np.full(self.n, np.inf)
        if position_limits is None:
            self.q_min, self.q_max = -inf, inf.copy()
        else:
            p = np.asarray(position_limits, dtype=float)
            if p.shape != (self.n, 2):
                raise LimitError(f'position_limits: expected shape ({self.n}, 2), got {p.shape}')
            if np.any(np.isnan(p)) or np.any(p[:, 0] >= p[:, 1]):
                j = int(np.argmax(np.isnan(p).any(axis=1) | (p[:, 0] >= p[:, 1])))
                raise LimitError(f'position_limits[{j}]: lower must be below upper, got '
                                 f'{p[j].tolist()}')
            self.q_min, self.q_max = p[:, 0].copy(), p[:, 1].copy()
        self.v_max = inf.copy() if velocity_limits is None else as_limit(
            velocity_limits, self.n, 'velocity_limits', allow_inf=True)
        self.a_max = inf.copy() if acceleration_limits is None else as_limit(
            acceleration_limits, self.n, 'acceleration_limits', allow_inf=True)
        self.controller = controller if controller is not None else JointPD()
        self._q0 = _state(q0, self.n, 'q0')
        self._qd0 = _state(qd0, self.n, 'qd0')
        self.reset()

    @classmethod
    def from_robot(cls, robot, dt=1e-3, controller=None, q0=None, qd0=None):
        """Build from a kinematics Robot: its ``n`` and ``limits`` (position, velocity, accel)."""
        lim = robot.limits
        return cls(robot.n, dt, position_limits=getattr(lim, 'position', None),
                   velocity_limits=getattr(lim, 'velocity', None),
                   acceleration_limits=getattr(lim, 'acceleration', None),
                   q0=q0, qd0=qd0, controller=controller)

    # -- state ------------------------------------------------------------------------------
    @property
    def state(self):
        """Current :data:`ArmState` (copies)."""
        return ArmState(self.t, self.q.copy(), self.qd.copy(), self.qdd.copy())

    def reset(self, q=None, qd=None):
        """Set the state (default: the initial state), t = 0, and hold it (mode ``'rest'``).

        With a non-zero ``qd`` the arm first decelerates to rest within the limits.
        """
        q = self._q0 if q is None else _state(q, self.n, 'q')
        qd = self._qd0 if qd is None else _state(qd, self.n, 'qd')
        bad = position_violation(q, np.column_stack((self.q_min, self.q_max)))
        if bad is not None:
            j = bad[1]
            raise LimitError(f'q[{j}]: {q[j]:g} is outside the position limits '
                             f'[{self.q_min[j]:g}, {self.q_max[j]:g}]')
        bad = np.abs(qd) > self.v_max
        if bad.any():
            j = int(np.argmax(bad))
            raise LimitError(f'qd[{j}]: |{qd[j]:g}| is above the velocity limit {self.v_max[j]:g}')
        self.t = 0.0
        self.q = np.array(q, dtype=float)
        self.qd = np.array(qd, dtype=float)
        self.qdd = np.zeros(self.n)
        self.fault = None
        self.setpoint = self.controller.hold_setpoint(self.state)
        self.mode = DECELERATE if np.any(self.qd != 0) else REST

    def set_initial_state(self, q0=None, qd0=None):
        """Change the state :meth:`reset` returns to (zeros when None); validated there."""
        self._q0 = _state(q0, self.n, 'q0')
        self._qd0 = _state(qd0, self.n, 'qd0')

    def command(self, setpoint):
        """Track ``setpoint`` (for :class:`JointPD`: ``(q_d, qd_d, qdd_d)``; None entries = 0).

        Raises :class:`PlanningError` for a malformed setpoint; the previous one is kept then.
        """
        self.setpoint = self.controller.check_setpoint(setpoint, self.n)
        self.mode = TRACK
        self.fault = None

    def set_controller(self, controller, setpoint=None):
        """Switch the control law; holds the current position unless a setpoint is given."""
        self.controller = controller
        self.fault = None
        if setpoint is None:
            self.setpoint = controller.hold_setpoint(self.state)
            self.mode = REST if np.all(self.qd == 0) else DECELERATE
        else:
            self.command(setpoint)

    def decelerate(self):
        """Brake every joint at its acceleration limit to rest, then hold there."""
        if self.mode != REST or np.any(self.qd != 0):
            self.mode = DECELERATE

    # -- integration ------------------------------------------------------------------------
    def _envelope(self, d):
        """Largest speed v after this step from which the joint still stops within a_max.

        ``d`` = distance to the limit minus the travel qd dt / 2 of this step; with v after the
        step the joint covers v dt / 2 more, then brakes over v^2 / (2 a_max) (exact under a
        zero-order hold): v^2 / (2 a) + v dt / 2 <= d.
        """
        a, dt = self.a_max, self.dt
        d = np.maximum(d, 0.0)
        with np.errstate(invalid='ignore'):
            v = a * (np.sqrt(0.25 * dt * dt + 2.0 * d / a) - 0.5 * dt)
        return np.where(np.isfinite(a), v, np.inf)

    def step(self):
        """Advance one period ``dt``; returns a :data:`StepResult`."""
        dt = self.dt
        q, qd = self.q, self.qd
        stopped, fault = False, None
        if self.mode != DECELERATE and self.fault is None:
            try:
                qdd_cmd = np.asarray(self.controller.command(
                    ArmState(self.t, q, qd, self.qdd), self.setpoint), dtype=float)
                if qdd_cmd.shape != (self.n,) or not np.all(np.isfinite(qdd_cmd)):
                    fault = f'returned {qdd_cmd.tolist()}'
            except Exception as exc:  # noqa: BLE001 - any controller failure stops the arm safely
                fault = f'raised {exc!r}'
            if fault is not None:
                fault = f'{type(self.controller).__name__} {fault}: decelerating to rest'
                self.fault = fault
                self.mode = DECELERATE
        if self.mode == DECELERATE or self.fault is not None:
            # reach zero velocity exactly, never faster than a_max
            qdd_cmd = -np.sign(qd) * np.minimum(self.a_max, np.abs(qd) / dt)
        flags = np.zeros(self.n, dtype=np.uint8)
        # velocity bounds after the step: v_max and the braking envelope to each position limit
        v_hi = np.minimum(self.v_max, self._envelope(self.q_max - q - 0.5 * qd * dt))
        v_lo = -np.minimum(self.v_max, self._envelope(q - self.q_min + 0.5 * qd * dt))
        a_hi = (v_hi - qd) / dt
        a_lo = (v_lo - qd) / dt
        qdd = np.minimum(np.maximum(qdd_cmd, a_lo), a_hi)
        bound = qdd != qdd_cmd
        if bound.any():
            # which bound bit: v_max or the position envelope
            env_hi = v_hi < self.v_max
            env_lo = v_lo > -self.v_max
            pos = (bound & (((qdd_cmd > a_hi) & env_hi) | ((qdd_cmd < a_lo) & env_lo)))
            flags[pos] |= POSITION_LIMIT
            flags[bound & ~pos] |= VELOCITY_LIMIT
        over = np.abs(qdd) > self.a_max
        if over.any():
            qdd = np.clip(qdd, -self.a_max, self.a_max)
            flags[over] |= ACCELERATION_LIMIT
        q_new = q + qd * dt + 0.5 * qdd * dt * dt
        qd_new = qd + qdd * dt
        cross = (q_new > self.q_max) | (q_new < self.q_min)
        if cross.any():
            q_new = np.clip(q_new, self.q_min, self.q_max)
            qd_new[cross] = 0.0
            flags[cross] |= POSITION_LIMIT
        self.q, self.qd, self.qdd = q_new, qd_new, qdd
        self.t += dt
        if self.mode == DECELERATE and not np.any(qd_new):
            self.mode = REST
            if self.fault is None:
                self.setpoint = self.controller.hold_setpoint(self.state)
            stopped = True
        return StepResult(flags, self.mode, stopped, fault)

    def track(self, trajectory, t_end=None):
        """Simulate following ``trajectory`` (q, qd, qdd evaluated at each step's start time).

        The simulation clock restarts at ``trajectory.t0`` with the current state. Returns
        ``(t, q, qd, qdd, flags)`` arrays of shape (N,) / (N, n) including the start state; qdd[k]
        is the acceleration applied from t[k] to t[k+1] (the last row repeats the one before).
        """
        t_end = trajectory.tf if t_end is None else float(t_end)
        steps = int(np.floor((t_end - trajectory.t0) / self.dt + 1e-9))
        t = trajectory.t0 + np.arange(steps + 1) * self.dt
        ref = trajectory.sample_at(t)
        Q = np.empty((steps + 1, self.n))
        QD = np.empty_like(Q)
        QDD = np.zeros_like(Q)
        F = np.zeros((steps + 1, self.n), dtype=np.uint8)
        self.t = float(t[0])
        Q[0], QD[0] = self.q, self.qd
        for k in range(steps):
            self.command((ref.q[k], ref.qd[k], ref.qdd[k]))
            r = self.step()
            Q[k + 1], QD[k + 1], QDD[k], F[k] = self.q, self.qd, self.qdd, r.flags
        if steps:
            QDD[-1] = QDD[-2]
        return t, Q, QD, QDD, F


class LoopStats:
    """Rolling record of loop step start times: achieved rate and period jitter."""

    def __init__(self, period, size):
        self.period = period
        self.starts = np.zeros(size)
        self.late = np.zeros(size)
        self.k = 0
        self.overruns = 0

    def add(self, start, lateness):
        """Record one step that started at ``start`` (s), ``lateness`` after its deadline."""
        i = self.k % self.starts.size
        self.starts[i] = start
        self.late[i] = lateness
        self.k += 1

    def summary(self):
        """Dict of rate_hz, period_mean_us, period_std_us, period_p99_us, period_max_us,
        late_max_us, overruns over the window (steps in order)."""
        m = min(self.k, self.starts.size)
        if m < 3:
            return {}
        i = self.k % self.starts.size
        s = np.roll(self.starts, -i)[-m:] if self.k > self.starts.size else self.starts[:m]
        late = self.late[:m] if self.k <= self.late.size else self.late
        dt = np.diff(s)
        return {'rate_hz': float((m - 1) / (s[-1] - s[0])),
                'period_mean_us': float(dt.mean() * 1e6),
                'period_std_us': float(dt.std() * 1e6),
                'period_p99_us': float(np.percentile(np.abs(dt - self.period), 99) * 1e6),
                'period_max_us': float(dt.max() * 1e6), 'late_max_us': float(late.max() * 1e6),
                'overruns': self.overruns, 'steps': self.k}
