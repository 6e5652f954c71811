"""Trajectory execution the way ros2_control's joint_trajectory_controller (JTC) does it, ROS-free.

:class:`TrajectoryExecutor` takes whole trajectories (joint names, point times, positions and
optionally velocities and accelerations), validates them (:func:`validate_points`, JTC's
``validate_trajectory_msg`` plus finite numbers and the joint limits), interpolates them locally
and gives the reference ``(q, qd, qdd)`` for any time, checks path, goal and goal-time tolerances
against the measured state and reports how each trajectory ended. ``ros/sim_arm`` calls it at
``control_rate``; everything here is plain numpy and testable without ROS.

Times are seconds on the caller's clock (the node passes ROS time relative to its start).

Interpolation between points, from what the points carry (JTC's ``interpolation_method:
splines``): positions only -> linear; positions and velocities -> cubic Hermite; positions,
velocities and accelerations -> quintic. ``'none'`` holds each point until the next one.

Start and replacement: a trajectory starts at ``start_time`` (the message's header stamp; 0 =
on arrival). It replaces the running one (or a pending one that starts first) at that time. A
first point later than that time is reached from the current reference (q, qd, qdd) by a
quintic, so position, velocity and acceleration are continuous across the switch; a first point
at time 0 is taken as given (it should equal the current reference, as the planner node sends
it). A trajectory that arrives after its start time is delayed to its arrival when it starts at
rest where the reference rests; otherwise it is joined, not jumped to: a quintic from the
current reference reaches the trajectory's state ``late_join`` (0.1 s; longer, up to 0.8 s, when
needed to keep the acceleration limits) later.

Outcomes (:data:`Outcome`): ``SUCCESSFUL`` once the last point's time has passed and every joint
is within the goal tolerance; ``GOAL_TOLERANCE_VIOLATED`` when that has not happened within
``goal_time`` after the end (0 = wait for it without a limit, as JTC does);
``PATH_TOLERANCE_VIOLATED`` when the error leaves the path tolerance before the end (the arm then
brakes to rest from its measured state within the acceleration limits and holds); ``PREEMPTED``
(code ``INVALID_GOAL``, as JTC on Jazzy) when another trajectory replaces it; ``canceled`` when
:meth:`TrajectoryExecutor.cancel` brakes it to rest within the acceleration limits.
"""

import math
from collections import namedtuple

import numpy as np

from .errors import LimitError
from .errors import TrajectoryRejectedError as Rejected
from .multipoint import quintic_hermite_coeffs
from .profiles import brake
from .trajectory import Trajectory

# control_msgs/action/FollowJointTrajectory Result error codes
SUCCESSFUL = 0
INVALID_GOAL = -1
INVALID_JOINTS = -2
OLD_HEADER_TIMESTAMP = -3
PATH_TOLERANCE_VIOLATED = -4
GOAL_TOLERANCE_VIOLATED = -5
CODE_NAMES = {SUCCESSFUL: 'SUCCESSFUL', INVALID_GOAL: 'INVALID_GOAL',
              INVALID_JOINTS: 'INVALID_JOINTS', OLD_HEADER_TIMESTAMP: 'OLD_HEADER_TIMESTAMP',
              PATH_TOLERANCE_VIOLATED: 'PATH_TOLERANCE_VIOLATED',
              GOAL_TOLERANCE_VIOLATED: 'GOAL_TOLERANCE_VIOLATED'}
INTERPOLATION_METHODS = ('splines', 'none')
LIMIT_SLACK = 1e-9          # relative: a point at exactly the limit is accepted
LATE_JOIN = 0.1             # s: a trajectory arriving after its start is joined over this long

Points = namedtuple('Points', 'times q qd qdd given')
Points.__doc__ = ('A validated trajectory in the executor\'s joint order: times (N,) s from the '
                  'start, q (N, n), qd and qdd (N, n) or None, given (n,) bool: the joints the '
                  'message named (the others hold their reference position).')

Outcome = namedtuple('Outcome', 'tag status code message')
Outcome.__doc__ = ("How a trajectory ended: its tag, status 'succeeded' | 'aborted' | "
                   "'canceled', a FollowJointTrajectory error code and a message naming the "
                   'joint and the value.')

Tolerances = namedtuple('Tolerances', 'path goal goal_time')
Tolerances.__doc__ = ('Per-joint tolerances: path and goal are (3, n) arrays (rows position, '
                      'velocity, acceleration; 0 = not checked), goal_time in s (0 = no limit).')


def default_tolerances(n, path=(0.0, 0.0, 0.0), goal=(0.0, 0.0, 0.0), goal_time=0.0):
    """Tolerances with the same (position, velocity, acceleration) for every joint; each entry
    may also be an (n,) array."""
    p = np.array([np.broadcast_to(np.asarray(v, dtype=float), (n,)) for v in path])
    g = np.array([np.broadcast_to(np.asarray(v, dtype=float), (n,)) for v in goal])
    for name, a in (('path_tolerance', p), ('goal_tolerance', g)):
        if not np.all(np.isfinite(a)) or np.any(a < 0):
            raise LimitError(f'{name}: must be finite and >= 0, got {a.tolist()}')
    if not (np.isfinite(goal_time) and goal_time >= 0):
        raise LimitError(f'goal_time: must be finite and >= 0, got {goal_time}')
    return Tolerances(p, g, float(goal_time))


def merge_tolerances(default, joint_names, path=(), goal=(), goal_time=0.0):
    """The goal's tolerances over ``default``, as JTC: ``path``/``goal`` are (name, position,
    velocity, acceleration) tuples; 0 keeps the default, -1 erases it (not checked), > 0 sets
    it; ``goal_time`` 0 keeps the default."""
    index = {name: j for j, name in enumerate(joint_names)}
    out = []
    for field, base, items in (('path_tolerance', default.path, path),
                               ('goal_tolerance', default.goal, goal)):
        tol = base.copy()
        for name, *values in items:
            if name not in index:
                raise Rejected(INVALID_JOINTS, f'{field}: unknown joint {name!r} '
                                         f'(controller joints: {", ".join(joint_names)})')
            for row, (what, v) in enumerate(zip(('position', 'velocity', 'acceleration'),
                                                values)):
                v = float(v)
                if v == -1.0:
                    tol[row, index[name]] = 0.0
                elif v > 0 and np.isfinite(v):
                    tol[row, index[name]] = v
                elif v != 0:
                    raise Rejected(INVALID_GOAL, f'{field}: {name} {what} {v!r} is '
                                             'not a tolerance (> 0, 0 = default, -1 = none)')
        out.append(tol)
    goal_time = float(goal_time)
    if not (np.isfinite(goal_time) and goal_time >= 0):
        raise Rejected(INVALID_GOAL, f'goal_time_tolerance: {goal_time!r} must be '
                                 '>= 0')
    return Tolerances(out[0], out[1], goal_time if goal_time > 0 else default.goal_time)


def _rows(field, rows, n_names, n_points, required):
    """(N, n) float array of a per-point field, or None when every point leaves it empty."""
    sizes = np.fromiter((len(r) for r in rows), dtype=int, count=n_points)
    if not sizes.any() and not required:
        return None
    bad = np.flatnonzero(sizes != n_names)
    if bad.size:
        k = int(bad[0])
        raise Rejected(INVALID_GOAL, f'points[{k}].{field}: expected {n_names} values '
                                 f'(one per joint name), got {int(sizes[k])}')
    a = np.array([np.asarray(r, dtype=float) for r in rows]).reshape(n_points, n_names)
    bad = ~np.isfinite(a)
    if bad.any():
        k, j = (int(x[0]) for x in np.nonzero(bad))
        raise Rejected(INVALID_GOAL, f'points[{k}].{field}[{j}]: not finite '
                                 f'({float(a[k, j])})')
    return a


def validate_points(names, times, positions, velocities, accelerations, efforts, joint_names,
                    position_limits, velocity_limits, acceleration_limits, max_points,
                    allow_partial=False):
    """Check a trajectory and return it as :data:`Points` in ``joint_names`` order.

    ``names`` are the message's joint names (any order), ``times`` the points'
    time_from_start (s), ``positions``/``velocities``/``accelerations``/``efforts`` one sequence
    per point (empty = not given). Raises :class:`TrajectoryRejectedError` with the JTC error code:
    INVALID_JOINTS for empty, unknown, duplicate or (without ``allow_partial``) missing joints;
    INVALID_GOAL for no points, more than ``max_points``, sizes that do not match the names,
    non-finite numbers, negative or not strictly increasing times, efforts, and positions,
    velocities or accelerations outside the limits. Messages name the joint and the value.
    """
    names = list(names)
    n = len(joint_names)
    if not names:
        raise Rejected(INVALID_JOINTS, 'joint_names: empty')
    index = {name: j for j, name in enumerate(joint_names)}
    unknown = [x for x in names if x not in index]
    if unknown:
        raise Rejected(INVALID_JOINTS, f'joint_names: unknown joint {unknown[0]!r} '
                                 f'(controller joints: {", ".join(joint_names)})')
    if len(set(names)) != len(names):
        dup = next(x for x in names if names.count(x) > 1)
        raise Rejected(INVALID_JOINTS, f'joint_names: {dup!r} appears more than once')
    if len(names) != n and not allow_partial:
        missing = [x for x in joint_names if x not in names]
        raise Rejected(INVALID_JOINTS, f'joint_names: missing {", ".join(missing)} '
                                 '(the controller needs all its joints; allow_partial_joints_goal'
                                 ' is false)')
    N = len(times)
    if N == 0:
        raise Rejected(INVALID_GOAL, 'points: empty trajectory')
    if N > max_points:
        raise Rejected(INVALID_GOAL, f'points: {N} points, more than max_points '
                                 f'{max_points}')
    t = np.asarray(times, dtype=float)
    if not np.all(np.isfinite(t)) or np.any(t < 0):
        k = int(np.argmax(~np.isfinite(t) | (t < 0)))
        raise Rejected(INVALID_GOAL, f'points[{k}].time_from_start: '
                                      f'{float(t[k])!r} s is not a time >= 0')
    dt = np.diff(t)
    if np.any(dt <= 0):
        k = int(np.argmax(dt <= 0))
        raise Rejected(INVALID_GOAL, f'points[{k + 1}].time_from_start: {t[k + 1]:g} s '
                                 f'is not after points[{k}] ({t[k]:g} s); times must be strictly '
                                 'increasing')
    if N == 1 and t[0] == 0:
        raise Rejected(INVALID_GOAL, 'points[0].time_from_start: a single point needs '
                                 'a time > 0 to be reached from the current state')
    m = len(names)
    q = _rows('positions', positions, m, N, required=True)
    qd = _rows('velocities', velocities, m, N, required=False)
    qdd = _rows('accelerations', accelerations, m, N, required=False)
    if efforts is not None and any(len(e) for e in efforts):
        raise Rejected(INVALID_GOAL, 'points[].effort: not supported (the controller '
                                 'commands positions, velocities and accelerations)')
    if qdd is not None and qd is None:
        raise Rejected(INVALID_GOAL, 'points[].accelerations given without velocities')
    cols = np.array([index[x] for x in names])
    names_arr = np.asarray(names)
    if position_limits is not None:
        lo, hi = position_limits[cols, 0], position_limits[cols, 1]
        span = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
        bad = (q < lo - LIMIT_SLACK * span) | (q > hi + LIMIT_SLACK * span)
        if bad.any():
            k, j = (int(x[0]) for x in np.nonzero(bad))
            raise Rejected(INVALID_GOAL, f'points[{k}].positions: {names_arr[j]} = '
                                     f'{q[k, j]:.6g} is outside the position limits '
                                     f'[{lo[j]:.6g}, {hi[j]:.6g}]')
    for field, a, lim in (('velocities', qd, velocity_limits),
                          ('accelerations', qdd, acceleration_limits)):
        if a is None or lim is None:
            continue
        lim = lim[cols]
        bad = np.abs(a) > lim * (1 + LIMIT_SLACK)
        if bad.any():
            k, j = (int(x[0]) for x in np.nonzero(bad))
            raise Rejected(INVALID_GOAL, f'points[{k}].{field}: {names_arr[j]} = '
                                     f'{a[k, j]:.6g} is over the limit {lim[j]:.6g}')
    full = np.zeros((N, n))
    full[:, cols] = q
    given = np.zeros(n, dtype=bool)
    given[cols] = True
    out = [full]
    for a in (qd, qdd):
        if a is None:
            out.append(None)
        else:
            b = np.zeros((N, n))
            b[:, cols] = a
            out.append(b)
    return Points(t, out[0], out[1], out[2], given)


def segment_coeffs(h, q, qd, qdd, method='splines'):
    """Ascending local-time coefficients (M-1, 6, n) between M points, segment durations h
    (M-1,): linear (q only), cubic Hermite (q, qd) or quintic (q, qd, qdd); 'none' holds each
    point's position until the next one."""
    M, n = q.shape
    c = np.zeros((M - 1, 6, n))
    hh = h[:, None]
    c[:, 0] = q[:-1]
    if method == 'none':
        return c
    if qd is None:
        c[:, 1] = (q[1:] - q[:-1]) / hh
    elif qdd is None:
        s = (q[1:] - q[:-1]) / hh
        v0, v1 = qd[:-1], qd[1:]
        c[:, 1] = v0
        c[:, 2] = (3 * s - 2 * v0 - v1) / hh
        c[:, 3] = (v0 + v1 - 2 * s) / (hh * hh)
    else:
        c[:] = quintic_hermite_coeffs(hh, q[:-1], qd[:-1], qdd[:-1], q[1:], qd[1:],
                                      qdd[1:]).transpose(1, 0, 2)
    return c


class _Run:
    """One trajectory the executor has accepted: its interpolated Trajectory on the executor
    clock, the time it takes over, its end time and tolerances."""

    __slots__ = ('tag', 'points', 'start', 'switch', 'traj', 'end', 'tol', 'basis', 'given_mask',
                 'before')

    def __init__(self, tag, points, start, switch, tol):
        self.tag, self.points, self.start, self.switch, self.tol = tag, points, start, switch, tol
        self.traj = self.before = None     # before: a pending run that starts first
        self.end = start + float(points.times[-1])
        self.basis = None       # the reference (q, qd, qdd) it was built from, at switch
        self.given_mask = points.given


class TrajectoryExecutor:
    """A joint trajectory controller's trajectory handling (see the module docstring).

    Parameters: the controller's ``joint_names``; ``position_limits`` (n, 2),
    ``velocity_limits`` and ``acceleration_limits`` (n,) arrays or None; ``tolerances``
    (:func:`default_tolerances`); ``max_points``; ``interpolation`` (:data:`INTERPOLATION_METHODS`);
    ``allow_partial`` (goals may name a subset of the joints; the others hold); ``q0`` the
    position held at the start.
    """

    def __init__(self, joint_names, position_limits=None, velocity_limits=None,
                 acceleration_limits=None, tolerances=None, max_points=10000,
                 interpolation='splines', allow_partial=False, q0=None, late_join=LATE_JOIN):
        self.joint_names = list(joint_names)
        self.n = n = len(self.joint_names)
        self.position_limits = position_limits
        self.velocity_limits = velocity_limits
        self.acceleration_limits = (np.full(n, np.inf) if acceleration_limits is None
                                    else np.asarray(acceleration_limits, dtype=float))
        self.tolerances = tolerances if tolerances is not None else default_tolerances(n)
        self.max_points = int(max_points)
        if interpolation not in INTERPOLATION_METHODS:
            raise LimitError(f'interpolation_method: {interpolation!r} is not one of '
                             f'{", ".join(INTERPOLATION_METHODS)}')
        self.interpolation = interpolation
        self.allow_partial = bool(allow_partial)
        self.late_join = float(late_join)
        self.hold(np.zeros(n) if q0 is None else q0)

    # -- input --------------------------------------------------------------------------------
    def validate(self, names, times, positions, velocities=(), accelerations=(), efforts=None):
        """:func:`validate_points` with this executor's joints, limits and options. Empty
        ``velocities``/``accelerations`` sequences mean none for every point."""
        N = len(times)
        velocities = [()] * N if len(velocities) == 0 else velocities
        accelerations = [()] * N if len(accelerations) == 0 else accelerations
        return validate_points(names, times, positions, velocities, accelerations, efforts,
                               self.joint_names,
                               self.position_limits, self.velocity_limits,
                               self.acceleration_limits, self.max_points, self.allow_partial)

    def submit(self, points, start_time, now, tolerances=None, tag=None):
        """Accept validated ``points`` starting at ``start_time`` (<= 0 or None: now).

        Returns the :data:`Outcome` list of what it replaced (a pending trajectory, and the
        running one once the new one takes over: reported here, at acceptance). Raises
        :class:`TrajectoryRejectedError` (OLD_HEADER_TIMESTAMP) when it ends before ``now``.
        """
        start = now if start_time is None or start_time <= 0 else float(start_time)
        if start + points.times[-1] < now:
            raise Rejected(OLD_HEADER_TIMESTAMP, f'header.stamp: the trajectory ends '
                                     f'{now - start - points.times[-1]:.3f} s in the past')
        tol = tolerances if tolerances is not None else self.tolerances
        if start < now and self._starts_here(points, now):
            start = now               # late, but from rest where the arm is: just delayed
        run = _Run(tag, points, start, max(start, now), tol)
        self._build(run, self._reference_at(run.switch))
        replaced = []
        for old in (self.pending, self.active):
            if old is not None and old.tag is not None:
                replaced.append(Outcome(old.tag, 'aborted', INVALID_GOAL,
                                        'preempted by a new trajectory'))
        if self.pending is not None and self.pending.switch < run.switch:
            # a pending one that starts first still runs until this one's start, as a running one
            self.pending.tag, run.before = None, self.pending
        self.pending = run
        if run.switch <= now:
            self._activate(now)
        else:
            # the running one continues until the new one's start; it has been replaced
            if self.active is not None:
                self.active.tag = None
        return replaced

    def _starts_here(self, points, now):
        """True when ``points`` begin at time 0, at rest, where the reference rests at now."""
        q, qd, qdd = self._reference_at(now)
        if points.times[0] != 0 or np.any(qd) or np.any(qdd):
            return False
        g = points.given
        if points.qd is not None and np.any(points.qd[0][g]):
            return False
        return bool(np.all(np.abs(points.q[0][g] - q[g]) <= 1e-9 * (1 + np.abs(q[g]))))

    def cancel(self, now, tag=None):
        """Brake the reference to rest within the acceleration limits (all joints together) and
        hold there. With a ``tag``, only when that trajectory is pending or running. Returns the
        canceled :data:`Outcome` list."""
        runs = [r for r in (self.pending, self.active) if r is not None]
        if tag is not None and not any(r.tag == tag for r in runs):
            return []
        out = [Outcome(r.tag, 'canceled', SUCCESSFUL, 'canceled: braking to rest')
               for r in runs if r.tag is not None]
        q, qd, _ = self.reference(now)
        self._brake(q, qd, now)
        return out

    def hold(self, q):
        """Drop every trajectory (no outcome) and hold ``q`` at rest."""
        self.active = self.pending = None
        self._hold = np.array(q, dtype=float)
        self._stop = None

    @property
    def active_tag(self):
        """Tag of the trajectory that decides the next outcome (pending, else running)."""
        for r in (self.pending, self.active):
            if r is not None and r.tag is not None:
                return r.tag
        return None

    @property
    def executing(self):
        """True while a trajectory is running or waiting for its start time."""
        return self.active is not None or self.pending is not None

    # -- the control step -------------------------------------------------------------------
    def reference(self, now):
        """The reference (q, qd, qdd) at ``now``, (n,) arrays, without side effects."""
        return self._reference_at(now)

    def update(self, now, q, qd, qdd=None):
        """One control step at ``now`` with the measured state: switches to a pending
        trajectory at its start, checks the tolerances. Returns ``(reference, outcomes)``,
        reference = (q, qd, qdd)."""
        outcomes = []
        due = next((r for r in self._queue() if now >= r.switch), None)
        if due is not None:
            self._activate(now, due)
        run = self.active
        ref = self._reference_at(now)
        if run is not None and run.tag is None:
            # a trajectory without a goal (the topic, or one already replaced): no tolerances
            if now > run.end:
                self._finish()
        elif run is not None:
            if now <= run.end:
                bad = self._violation(run.tol.path, ref, q, qd, qdd, run.given_mask)
                if bad is not None:
                    msg = f'path tolerance violated: {bad} at t = {now - run.start:.3f} s'
                    if run.tag is not None:
                        outcomes.append(Outcome(run.tag, 'aborted', PATH_TOLERANCE_VIOLATED, msg))
                    self._brake(q, qd, now)
                    return self._reference_at(now), outcomes
            else:
                bad = self._violation(run.tol.goal, ref, q, qd, qdd, run.given_mask)
                late = now - run.end
                if bad is None:
                    if run.tag is not None:
                        outcomes.append(Outcome(run.tag, 'succeeded', SUCCESSFUL,
                                                f'goal reached {late:.3f} s after the end'))
                    self._finish()
                elif run.tol.goal_time > 0 and late > run.tol.goal_time:
                    msg = (f'goal tolerance violated {late:.3f} s after the end (goal_time '
                           f'{run.tol.goal_time:g} s): {bad}')
                    if run.tag is not None:
                        outcomes.append(Outcome(run.tag, 'aborted', GOAL_TOLERANCE_VIOLATED, msg))
                    self._finish()
        return ref, outcomes

    # -- internals ----------------------------------------------------------------------------
    def _queue(self):                 # the pending runs, the latest start first
        r = self.pending
        while r is not None:
            yield r
            r = r.before

    def _reference_at(self, t):
        for r in self._queue():       # what will run at t: a pending run from its switch on
            if t >= r.switch and r.traj is not None:
                return r.traj.state(t)
        if self.active is not None:
            return self.active.traj.state(t)
        if self._stop is not None:
            return self._stop.state(t)
        z = np.zeros(self.n)
        return self._hold.copy(), z, z.copy()

    def _violation(self, tol, ref, q, qd, qdd, mask):
        """'joint2 position error 0.0123 (tolerance 0.01)' for the first violated tolerance, or
        None. Rows position, velocity, acceleration; 0 = not checked."""
        actual = (q, qd, qdd)
        for row, what in enumerate(('position', 'velocity', 'acceleration')):
            if actual[row] is None:
                continue
            err = np.abs(np.asarray(ref[row]) - actual[row])
            bad = (tol[row] > 0) & (err > tol[row]) & mask
            if bad.any():
                j = int(np.argmax(bad))
                return (f'{self.joint_names[j]} {what} error {err[j]:.6g} (tolerance '
                        f'{tol[row][j]:.6g})')
        return None

    def _build(self, run, basis):
        """Interpolate ``run`` on the executor clock, from the reference ``basis`` at its switch
        time: joints it does not name hold basis' position; a first point after the switch is
        reached by a quintic from basis."""
        p = run.points
        q = p.q.copy()
        keep = ~p.given
        if keep.any():
            q[:, keep] = basis[0][keep]
        qd = None if p.qd is None else p.qd
        qdd = None if p.qdd is None else p.qdd
        T = run.start + p.times
        coeffs = [segment_coeffs(np.diff(T), q, qd, qdd, self.interpolation)] if T.size > 1 \
            else []
        breaks = list(T)
        if T[0] > run.switch:
            h = T[0] - run.switch
            if qd is not None:
                v1 = qd[0]
            elif T.size > 1 and self.interpolation != 'none':
                v1 = (q[1] - q[0]) / (T[1] - T[0])
            else:
                v1 = np.zeros(self.n)
            a1 = qdd[0] if qdd is not None else np.zeros(self.n)
            pre = quintic_hermite_coeffs(h, basis[0], basis[1], basis[2], q[0], v1, a1)
            coeffs.insert(0, pre[None])
            breaks.insert(0, run.switch)
        coeffs = np.concatenate(coeffs)
        if T[0] < run.switch and self.late_join > 0:
            breaks, coeffs = self._join(run.switch, basis, np.asarray(breaks), coeffs)
        run.traj = Trajectory.from_power_coeffs(breaks, coeffs, self.joint_names)
        run.basis = tuple(np.array(b) for b in basis)
        run.given_mask = p.given

    def _join(self, t0, basis, breaks, coeffs):
        """A trajectory that started before ``t0`` (it arrived late), joined instead of jumped
        to: a quintic from the reference ``basis`` at t0 to the trajectory's state a join time
        later, then the trajectory. The join time is ``late_join``, doubled (up to 8 times)
        until the quintic keeps the acceleration limits (if none does: the one closest to them;
        the arm's own limits then bite). Returns (breakpoints, coefficients)."""
        u = np.linspace(0.0, 1.0, 33)
        best = None
        for h in self.late_join * 2.0 ** np.arange(4):
            tb = t0 + h
            if tb >= breaks[-1]:
                end = _shift(coeffs[-1], breaks[-1] - breaks[-2])
                k = None
            else:
                k = int(np.searchsorted(breaks, tb, side='right')) - 1
                end = _shift(coeffs[k], tb - breaks[k])
            pre = quintic_hermite_coeffs(h, *basis, end[0], end[1], 2 * end[2])
            s = (u * h)[:, None]
            acc = 2 * pre[2] + 6 * pre[3] * s + 12 * pre[4] * s ** 2 + 20 * pre[5] * s ** 3
            ratio = float(np.max(np.abs(acc) / self.acceleration_limits))
            if best is None or ratio < best[0]:
                best = (ratio, tb, k, pre, end)
            if ratio <= 1 + 1e-9:
                break
        _, tb, k, pre, end = best         # within amax, else the join closest to it
        if k is None:
            return [t0, tb], pre[None]
        return (np.concatenate([[t0, tb], breaks[k + 1:]]),
                np.concatenate([pre[None], end[None], coeffs[k + 1:]]))

    def _activate(self, now, run=None):
        run = self.pending if run is None else run
        if run is self.pending:
            self.pending = None
        else:                         # an earlier pending one: the later ones still wait
            next(r for r in self._queue() if r.before is run).before = None
        basis = self._reference_at(run.switch)
        if not all(np.array_equal(a, b) for a, b in zip(basis, run.basis)):
            self._build(run, basis)      # the running trajectory changed since submit
        self.active, self._stop, run.before = run, None, None

    def _brake(self, q, qd, now):
        """Synchronized stop from (q, qd) at ``now`` within the acceleration limits, then hold."""
        self.active = self.pending = None
        q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
        amax = np.where(np.isfinite(self.acceleration_limits), self.acceleration_limits, 1e9)
        self._stop = brake(q, qd, amax, now, self.joint_names, min_duration=1e-3)
        self._hold = self._stop.position(self._stop.tf)

    def _finish(self):
        """The running trajectory is over: hold its end position."""
        run = self.active
        self._hold = run.traj.position(run.traj.tf)
        self._stop = None
        self.active = None


def _shift(c, s):
    """Ascending coefficients (6, n) of the polynomial with coefficients ``c`` re-expanded
    about local time ``s``: p(s + u) as a polynomial in u."""
    k = c.shape[0]
    i = np.arange(k)
    comb = np.array([[math.comb(b, a) if b >= a else 0 for b in range(k)] for a in range(k)])
    powers = np.where(i[None, :] >= i[:, None], float(s) ** np.maximum(i[None, :] - i[:, None],
                                                                       0), 0.0)
    return (comb * powers) @ c


def points_for(traj, rate, jump_tol=1e-9):
    """The points that make a trajectory controller reproduce ``traj``: (t (N,) s from its
    start, q, qd, qdd or None), at ``rate`` Hz plus every breakpoint of ``traj`` (no segment
    between two points contains one), each t in whole nanoseconds as a message carries it and
    sampled there (0.5 ns of rounding would bend a quintic segment shorter than 1 ms by 1e-3
    rad/s^2). Where ``traj``'s acceleration jumps at a breakpoint (a trapezoid's switches) no
    accelerations are given (one per point): the controller's cubic Hermite segments then
    reproduce piecewise quadratics exactly and cubics closely; otherwise (C2 plans) they are,
    and the segments are quintics.
    """
    t_uni = traj.times(rate)
    bp = traj.breakpoints
    t = np.union1d(t_uni, bp)
    # drop uniform samples closer than 1 us to a breakpoint (the breakpoint stays)
    near = np.isin(t, t_uni) & ~np.isin(t, bp) & (
        np.min(np.abs(t[:, None] - bp[None, :]), axis=1) < 1e-6)
    t = t[~near]
    # and the later of two breakpoints closer than 10 ns (two joints' switches 1e-10 s apart:
    # equal times in a message's nanoseconds); the end stays, the one before it goes
    keep = np.concatenate([[True], np.diff(t) >= 1e-8])
    if not keep[-1]:
        keep[-2:] = False, True
    rel = np.round((t[keep] - traj.t0) * 1e9) * 1e-9
    _, q, qd, qdd = traj.sample_at(traj.t0 + rel)
    inner = bp[1:-1]
    if inner.size:
        left = traj.acceleration(inner - 1e-7)
        right = traj.acceleration(inner)
        scale = max(float(np.max(np.abs(qdd))), 1.0)
        if np.max(np.abs(right - left)) > 1e-4 * scale + jump_tol:
            qdd = None
    return rel, q, qd, qdd
