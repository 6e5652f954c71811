"""Map a timed Cartesian path to a limit-respecting joint trajectory (:func:`plan_path`).

IK along the path (:mod:`.ik_path`), a quintic-Hermite joint trajectory through the IK samples
(:mod:`.joint_map`), a uniform slow-down of the law when a joint velocity or acceleration limit
would be broken, and errors that name the path parameter, the time and the position where the
path leaves the workspace, passes a singularity or a joint position limit.
"""

import re
from dataclasses import dataclass, field

import numpy as np

from ..errors import InfeasibleError, LimitError, PlanningError, SpecError
from ..limits import trajectory_position_violation
from ..multipoint import cubic_spline
from ..multipoint.topp import time_optimal_via
from ..timing import LimitReport, as_limit, bernstein_matrix, check_limits
from ..trajectory import Trajectory
from .ik_path import _continuation, _Task, _where
from .joint_map import _dense_ik, _joint_trajectory, _midpoint_deviation
from .paths import _Prefix
from .time_laws import TIME_LAWS, _check_law_fields, make_time_law
from .topp import time_optimal_law

__all__ = ['TaskPlan', 'plan_path']


@dataclass
class TaskPlan:
    """Result of :func:`plan_path`.

    ``trajectory``: joint trajectory (quintic Hermite through the IK samples); ``law``: the time
    law s(t) actually used (after any slow-down); ``slowdown``: the uniform time-scaling factor
    applied to the requested law (1 = as requested, > 1 slower because of joint limits, < 1 when
    the law was fitted to the limits); ``limits``: the final :data:`~.timing.LimitReport` (None
    without limits); ``info``: switch times, knot counts, IK residuals; ``warnings``: text.
    """

    trajectory: Trajectory
    law: Trajectory
    path: object
    robot: object
    task: object = None
    slowdown: float = 1.0
    limits: object = None
    info: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)

    def ee_position(self, t):
        """Actual EE position FK(q(t)) (N, 3) of the joint trajectory at times t."""
        q = self.trajectory.position(np.atleast_1d(np.asarray(t, dtype=float)))
        return self.robot.fk_batch(q)[:, :3, 3]

    def ee_desired(self, t):
        """Desired EE position p(s(t)) (N, 3) on the path."""
        s = self.law.position(np.atleast_1d(np.asarray(t, dtype=float)))[:, 0]
        return self.path.position(np.clip(s, 0.0, self.path.length))

    def ee_desired_state(self, t):
        """Desired task position, velocity and acceleration (p, pd, pdd), each (N, 3)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        s = np.clip(self.law.position(t)[:, 0], 0.0, self.path.length)
        sd, sdd = self.law.velocity(t)[:, 0], self.law.acceleration(t)[:, 0]
        p, dp, ddp = self.path.evaluate(s)
        return p, dp * sd[:, None], ddp * sd[:, None] ** 2 + dp * sdd[:, None]


def _limit_arrays(robot, vmax, amax):
    n = robot.n
    lim = getattr(robot, 'limits', None)
    out = []
    for given, key in ((vmax, 'velocity'), (amax, 'acceleration')):
        if given is not None:
            out.append(as_limit(given, n, f'limits.{key}'))
            continue
        arr = None if lim is None else np.asarray(getattr(lim, key, None), dtype=float)
        out.append(arr if arr is not None and arr.shape == (n,) and np.all(np.isfinite(arr))
                   and np.all(arr > 0) else None)
    return out


def plan_path(robot, q_start, path, time_law='quintic', duration=None, path_velocity=None,
              path_acceleration=None, cartesian_velocity=None, cartesian_acceleration=None,
              orientation='auto', goal_orientation=None, vmax=None, amax=None, rate=100.0,
              fit_to_limits=False, ik_tol=1e-10, jump_tol=0.3, singular_tol=1e-3, t0=0.0,
              verify=True, path_tol=1e-6):
    """Map a timed Cartesian path to a limit-respecting joint trajectory.

    Parameters
    ----------
    robot : kinematics.Robot
    q_start : (n,)
        Joint configuration at the start; FK(q_start) must be the path's start point.
    path : LinePath | CirclePath | SinusoidPath | CubicPath | any object with ``length``,
        ``unit`` and ``evaluate(s) -> (p, dp/ds, d2p/ds2)``.
    time_law, duration, path_velocity, path_acceleration, cartesian_velocity,
    cartesian_acceleration : see :func:`~.time_laws.make_time_law`.
    orientation : 'auto' | 'hold' | 'slerp' | 'free'
        See :func:`~.ik_path.controlled_rows`; 'slerp' goes to ``goal_orientation`` (quaternion
        x, y, z, w or a 3x3 rotation; for planar arms the angle phi in rad) with the same law as
        the position.
    vmax, amax : per-joint limits (default: the robot's). When the mapped trajectory would break
        them, the law is slowed down uniformly (time scaling), never clipped.
    rate : float
        IK samples per second along the motion (the joint trajectory interpolates them exactly
        with quintic Hermite segments from q, qd = J^-1 xd and qdd = J^-1 (xdd - Jdot qd)).
    fit_to_limits : bool
        Also speed the law up until the first joint limit is reached (shortest uniformly scaled
        motion); used when no timing is given.
    path_tol : float
        Largest EE position deviation (m) of the joint trajectory from the path between the IK
        samples, estimated at segment midpoints (at most 2048 of them, evenly spread); when
        it is exceeded the IK rate is doubled (up to 64x, reported as a warning) until it holds.
    verify : bool
        Take the slow-down factor from the exact peaks (:func:`~.timing.check_limits`), check the
        final joint trajectory again and store the report in ``TaskPlan.limits``. Without it the
        factor comes from a rigorous upper bound of every segment's peaks (Bernstein
        coefficients, slightly conservative): faster to compute, the limits hold either way.

    Raises :class:`PlanningError` naming the path parameter, time and position where the path
    leaves the workspace, crosses a singularity, would make the IK jump between branches, or
    leaves the joint position limits.
    """
    q_start = np.asarray(q_start, dtype=float).ravel()
    if q_start.shape != (robot.n,) or not np.all(np.isfinite(q_start)):
        raise SpecError('start.positions', f'expected {robot.n} finite joint values, got '
                                           f'{q_start.size}')
    task = _Task(robot, path, q_start, orientation, goal_orientation)
    vlim, alim = _limit_arrays(robot, vmax, amax)
    info = {'time_law': time_law, 'orientation': task.orientation}
    if time_law in TIME_LAWS:
        _check_law_fields(time_law, path_velocity, path_acceleration, cartesian_velocity,
                          cartesian_acceleration)
    if time_law == 'linear':
        _check_linear_at_rest(task)
    # 1. time law on the path parameter (Cartesian limits only, so far)
    law = None
    if time_law != 'time_optimal' or cartesian_velocity is not None \
            or cartesian_acceleration is not None or path_velocity is not None \
            or path_acceleration is not None:
        law = make_time_law(time_law, path.length, duration=duration, velocity=path_velocity,
                            acceleration=path_acceleration, t0=t0, path=path,
                            cartesian_velocity=cartesian_velocity,
                            cartesian_acceleration=cartesian_acceleration)
    # 2. IK continuation along the geometry (seeded by the previous solution)
    # under joint limits the time-optimal law is only known after the continuation: a failure
    # is then located in time on the time-optimal law of the part before it (not on the
    # Cartesian-only law, which would understate the time)
    joint_topp = time_law == 'time_optimal' and vlim is not None and alim is not None
    try:
        ks, kq, kqp = _continuation(task, q_start, None if joint_topp else law, ik_tol,
                                    jump_tol, singular_tol)
    except PlanningError as exc:
        if (law is None or joint_topp) and getattr(exc, 'path_s', None) is not None:
            t = _time_to_failure(task, exc, path_velocity, path_acceleration,
                                 cartesian_velocity, cartesian_acceleration, vlim, alim,
                                 ik_tol, jump_tol)
            if t is not None:
                # the first location of the message (as _where writes it without a law)
                msg = re.sub(r'(path parameter s = \S+ ' + re.escape(path.unit) + r')(?!,? t =)',
                             lambda mo: f'{mo.group(1)}, t = {t:.6g} s', str(exc), count=1)
                raise type(exc)(msg) from None
        raise
    info['ik_knots'] = int(ks.size)
    if joint_topp and law is None:
        return _joint_time_optimal(task, ks, kq, kqp, vlim, alim, t0, duration, ik_tol,
                                   jump_tol, path_tol, info)
    if time_law == 'time_optimal' and vlim is not None and alim is not None:
        # joint limits enter the phase-plane problem: q'(s) and q''(s) at a fine grid
        g = np.linspace(0.0, path.length, max(400, 4 * ks.size))
        qg, qpg, qppg = _dense_ik(task, ks, kq, kqp, g, ik_tol, jump_tol, law)
        law = time_optimal_law(path, cartesian_velocity, cartesian_acceleration,
                               joint_constraints=(g, qpg, qppg, vlim, alim),
                               path_velocity=path_velocity,
                               path_acceleration=path_acceleration)
        if t0:
            law = law.shifted(t0)
        if duration is not None:
            if duration < law.duration * (1 - 1e-9):
                raise InfeasibleError(f'time_optimal: duration {duration:g} s is shorter than '
                                      f'the minimum {law.duration:.6g} s under the limits')
            law = law.scaled(duration / law.duration)
    elif law is None:
        raise SpecError('cartesian_velocity', 'time_optimal: give cartesian_velocity/'
                                              'cartesian_acceleration or joint limits')
    # 3. dense IK at the sample times and the joint trajectory
    traj = _joint_trajectory(task, ks, kq, kqp, law, rate, ik_tol, jump_tol, singular_tol)
    dev = _midpoint_deviation(task, traj, law)
    rate0, dev0 = rate, dev
    while dev > path_tol and rate < 64 * rate0:
        rate *= 2.0
        traj = _joint_trajectory(task, ks, kq, kqp, law, rate, ik_tol, jump_tol, singular_tol)
        dev = _midpoint_deviation(task, traj, law)
    info['ik_rate'] = rate
    info['path_deviation'] = dev
    extra_warnings = []
    if rate != rate0:
        extra_warnings.append(f'ik_rate {rate0:g}/s raised to {rate:g}/s: between the IK samples '
                              f'the end effector was {dev0:.3g} m off the path (now {dev:.3g} m, '
                              f'tolerance {path_tol:g} m)')
    if dev > path_tol:
        extra_warnings.append(f'the end effector stays up to {dev:.3g} m off the path between the '
                              f'IK samples at ik_rate {rate:g}/s (tolerance {path_tol:g} m)')
    _check_position_limits(task, traj, law)
    # 4. joint velocity / acceleration limits: uniform time scaling of the law
    slowdown, report, warnings = 1.0, None, extra_warnings
    if vlim is not None or alim is not None:
        if verify:
            rep0 = check_limits(traj, vlim, alim)          # exact peaks
            pv, pa = rep0.peak_velocity, rep0.peak_acceleration
        else:
            pv, pa = _peak_bounds(traj)
        rv = float(np.max(pv / vlim)) if vlim is not None else 0.0
        ra = float(np.sqrt(np.max(pa / alim))) if alim is not None else 0.0
        k = max(rv, ra) if fit_to_limits else max(1.0, rv, ra)
        if k != 1.0 and k > 0:
            j = int(np.argmax(pv / vlim)) if rv >= ra else int(np.argmax(pa / alim))
            which = 'velocity' if rv >= ra else 'acceleration'
            lim = (vlim if rv >= ra else alim)[j]
            if fit_to_limits:
                # no requested timing to compare with: say what the fitted law is
                warnings.append(f'no timing given: {time_law} law fitted to the joint limits, '
                                f'duration {law.duration * k:.6g} s ({robot.joint_names[j]} '
                                f'{which} at its limit {lim:g})')
                info['fitted_to_limits'] = True
            elif k > 1 + 1e-6:
                warnings.append(f'{time_law} law slowed down {k:.6g}x (duration '
                                f'{law.duration:.6g} s -> {law.duration * k:.6g} s) to keep '
                                f'{robot.joint_names[j]} {which} within {lim:g}')
            k *= 1.0 + 1e-12
            traj = traj.scaled(k)
            law = law.scaled(k)
            slowdown = k
        if verify:
            # the peaks of the uniformly scaled trajectory are exactly pv/k and pa/k^2
            report = _scaled_report(traj, pv / slowdown, pa / slowdown ** 2, vlim, alim) \
                if slowdown != 1.0 else rep0
            if not report.ok:
                raise LimitError(f'joint limits broken after the time scaling: {report.worst}')
    info['duration'] = law.duration
    info['switch_times'] = [float(x) for x in law.breakpoints] if law.breakpoints.size <= 8 \
        else [law.t0, law.tf]
    return TaskPlan(traj, law, path, robot, task, slowdown, report, info, warnings)


def _joint_time_optimal(task, ks, kq, kqp, vlim, alim, t0, duration, ik_tol, jump_tol,
                        path_tol, info, samples=400, most=16):
    """time_optimal under joint limits only: the fastest joint motion along IK samples of the
    path (:func:`~trajectory_planner.multipoint.topp.time_optimal_via`), exactly within the
    limits, instead of a grid law slowed down uniformly.

    The joint path is the C2 spline through ``samples`` (at least 4 per continuation knot) IK
    solutions evenly spread in s; while the EE strays more than ``path_tol`` from the path
    between them, the samples are doubled (at most ``most`` times as many). The law s(t) is the
    C2 spline through (time, s) at the samples.
    """
    path, robot = task.path, task.robot
    n = max(samples, 4 * ks.size)
    while True:
        g = np.linspace(0.0, path.length, n)
        qg = _dense_ik(task, ks, kq, kqp, g, ik_tol, jump_tol, None)[0]
        traj = time_optimal_via(qg, vlim, alim, t0=t0, joint_names=robot.joint_names)
        law = cubic_spline(traj.waypoint_times, g)
        dev = _midpoint_deviation(task, traj, law)
        if dev <= path_tol or n >= most * max(samples, 4 * ks.size):
            break
        n = 2 * n - 1
    warnings = []
    if dev > path_tol:
        warnings.append(f'the end effector stays up to {dev:.3g} m off the path between the '
                        f'{n} IK samples (tolerance {path_tol:g} m)')
    if duration is not None:
        if duration < law.duration * (1 - 1e-9):
            raise InfeasibleError(f'time_optimal: duration {duration:g} s is shorter than '
                                  f'the minimum {law.duration:.6g} s under the limits')
        traj, law = traj.scaled(duration / law.duration), law.scaled(duration / law.duration)
    _check_position_limits(task, traj, law)
    report = check_limits(traj, vlim, alim)
    if not report.ok:
        raise LimitError(f'time_optimal: joint limits broken: {report.worst}')
    info.update(ik_samples=n, path_deviation=dev, duration=law.duration,
                switch_times=[law.t0, law.tf])
    return TaskPlan(traj, law, path, robot, task, 1.0, report, info, warnings)


def _time_to_failure(task, exc, V, A, vc, ac, vlim, alim, ik_tol, jump_tol):
    """Time at which the time-optimal law of the path before a failed continuation reaches
    its last good knot (None when that cannot be computed)."""
    ks, kq, kqp = exc.partial
    if ks.size < 2 or ks[-1] <= 0:
        return 0.0
    try:
        g = np.linspace(0.0, ks[-1], 401)
        _, qpg, qppg = _dense_ik(task, ks, kq, kqp, g, ik_tol, jump_tol, None)
        law = time_optimal_law(_Prefix(task.path, ks[-1]), vc, ac,
                               joint_constraints=(g, qpg, qppg, vlim, alim),
                               path_velocity=V, path_acceleration=A)
    except (PlanningError, FloatingPointError):
        return None
    return float(law.tf)


def _check_linear_at_rest(task):
    """The linear law starts and ends at full path speed: refuse it unless the task is at rest
    at both ends anyway (dx/ds = 0 there, e.g. sinusoid_path with whole half periods), since a
    robot cannot jump in velocity."""
    S = task.path.length
    _, x1, _ = task.targets(np.array([0.0, S]))
    scale = max(1.0, float(np.abs(task.targets(np.linspace(0.0, S, 33))[1]).max()))
    for i, (where, s) in enumerate((('start', 0.0), ('end', S))):
        slope = float(np.linalg.norm(x1[i]))
        if slope > 1e-9 * scale:
            raise SpecError('time_law', f'linear: the path is not at rest at its {where} '
                                        f'(|dx/ds| = {slope:.6g} at s = {s:.6g} '
                                        f'{task.path.unit}), so a constant path speed would '
                                        f'make the end effector jump in velocity there; use a '
                                        f'rest-to-rest law (quintic, cubic, sinusoidal, lspb, '
                                        f'trapezoidal or time_optimal)')


def _scaled_report(traj, pv, pa, vlim, alim, tol=1e-9):
    """LimitReport (as :func:`~.timing.check_limits` builds it) from given exact peaks."""
    ratio, worst = 0.0, ''
    for name, lim, peak in (('velocity', vlim, pv), ('acceleration', alim, pa)):
        if lim is None:
            continue
        r = peak / lim
        j = int(np.argmax(r))
        if r[j] > ratio:
            ratio = float(r[j])
            worst = f'{traj.joint_names[j]} {name} peak {peak[j]:.9g} vs limit {lim[j]:.9g}'
    return LimitReport(ratio <= 1.0 + tol, pv, pa, ratio, worst)


def _peak_bounds(traj):
    """Upper bounds of max |qd| and max |qdd| per joint over a PPoly trajectory.

    Each segment's derivative is written in the Bernstein basis on [0, 1] (local time / h); the
    largest |Bernstein coefficient| bounds the polynomial there (convex hull property).
    """
    pp = traj.curve
    c = pp.c[::-1]                                   # ascending local powers (k+1, m, n)
    d = c.shape[0] - 1
    h = np.diff(pp.x)[:, None]
    hp = h[None] ** np.arange(d)[:, None, None]      # h^0 .. h^(d-1)
    out = []
    for order in (1, 2):
        k = np.arange(d + 1 - order)
        fac = np.ones(k.size)
        for j in range(1, order + 1):
            fac = fac * (k + j)
        a = c[order:] * fac[:, None, None] * hp[:k.size]
        b = np.einsum('ik,kmn->imn', bernstein_matrix(k.size - 1), a)
        out.append(np.abs(b).max(axis=(0, 1)))
    return out


def _check_position_limits(task, traj, law):
    """Refuse a joint trajectory that leaves the robot's position limits anywhere (exact
    extrema of each polynomial segment, not only its ends), in path terms."""
    lim = getattr(task.robot, 'limits', None)
    if lim is None:
        return
    P = np.asarray(lim.position, dtype=float)
    if P.shape != (traj.n_joints, 2):
        return
    bad = trajectory_position_violation(traj, P, tol=1e-12)
    if bad is None:
        return
    t, qv, j = bad
    s = float(law.position(t)[0])
    raise LimitError(f'the path leaves the position limits of {task.robot.joint_names[j]} '
                     f'({qv:.6g} outside [{P[j, 0]:.6g}, {P[j, 1]:.6g}]) at '
                     f'{_where(task.path, law, s)}')
