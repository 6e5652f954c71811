"""``trajectory-planner send [SPEC] [--goal Q1,Q2,...]``: drive the running graph.

``--goal`` publishes a goal on ``goal``: the planner plans it with its own goal law and limits.

A SPEC (the ``plan`` command's YAML/JSON, '-' for stdin) is planned here exactly as ``plan``
plans it, with every field ``plan`` honours (``profile``, ``limits`` with ``jerk``,
``via_velocities``, ``timing``, ``cruise_velocity``, ``guarded``, the ``robot``'s limits, ...),
and that plan is sent on ``waypoints`` as timed points the planner rebuilds it from
(:func:`~trajectory_planner.online.waypoints_reproducing`: q and qd, and qdd for C2 plans, at
the breakpoints, or sampled at ``--rate`` Hz when the pieces need it; the rebuilt plan is within
1e-6 of the spec's and within its limits). A spec send cannot honour that way (a plan that does
not start and end at rest, more than ``--max-points`` points) is refused with exit 2 and one
line naming the field, as is a bad spec. The planner still checks the plan against its own
limits and refuses what is over them. The plan starts where the spec starts: the arm must be
there (within ``--tolerance``), or ``--approach`` first moves it there with a goal.

Before publishing, send waits (up to ``--timeout``) for the planner to be ready and for every
subscriber of the topic, the recorder's included (it subscribes once send's publisher shows up;
``--wait-for recorder`` waits for one however long discovery takes), and prints what it waits
for and what it found (:func:`~trajectory_planner.ros.discovery.wait_for_graph`); the message
is published reliably and send waits until its subscribers have acknowledged it, ``--no-wait``
included. It then waits for
``planned_trajectory`` and for the arm to settle at the last point, printing the progress every
second, and prints a summary: commanded peaks (the plan) next to the actual ones
(``joint_states``: |qd|, and |qdd| by finite differences) and the spec's limits, the tracking
error, and ``WARNING`` lines for tracking errors over 5 mrad, gaps in ``joint_states`` and
actual peaks over the spec's limits; then the controller's result (``planner: execution`` on
/diagnostics: SUCCEEDED, or ABORTED with the error code and reason, which exits 1). Exit code 1
when the planner rejects the request (its reason is printed) or nothing answers in time.

Example (with ``trajectory-planner demo``'s graph, or the nodes started by hand)::

    ROS_DOMAIN_ID=42 trajectory-planner send --goal 0.5,-0.3,1.0
    ROS_DOMAIN_ID=42 trajectory-planner send config/limits_goal.yaml --approach
"""

import sys
import time

from .plot import Run, measured_peaks, stream_warnings, tracking


def add_arguments(parser):
    """Declare the options of ``send``."""
    parser.add_argument('spec', nargs='?', metavar='SPEC',
                        help="plan spec (YAML/JSON, '-' for stdin): planned as `plan` plans it "
                             "and executed")
    parser.add_argument('--goal', metavar='Q1,Q2,...', help='goal positions (robot joint order)')
    parser.add_argument('--joints', metavar='NAME,...',
                        help='joint names for --goal (default: the robot\'s)')
    parser.add_argument('--robot', default=None,
                        help='robot for --goal\'s joint names, and a spec\'s robot when it names '
                             'none (default lab_3dof for --goal)')
    parser.add_argument('--timeout', type=float, default=10.0,
                        help='s to wait for the graph to be up and to answer (default 10)')
    parser.add_argument('--settle-timeout', type=float, default=5.0,
                        help='s after the planned duration to wait for the arm (default 5)')
    parser.add_argument('--tolerance', type=float, default=2e-3,
                        help='settled when every joint is this close to the goal; a spec\'s '
                             'start must be this close to the arm (default 2e-3)')
    parser.add_argument('--approach', action='store_true',
                        help='SPEC: first move the arm to the spec\'s start with a goal')
    parser.add_argument('--rate', type=float, default=100.0,
                        help='SPEC: Hz of the points sent when the plan\'s pieces need samples '
                             '(doubled until the planner rebuilds the plan; default 100)')
    parser.add_argument('--max-points', type=int, default=1000,
                        help='SPEC: most points to send (the planner\'s max_points; default 1000)')
    parser.add_argument('--wait-for', metavar='NODE,...', default='',
                        help='nodes that must be found and subscribed to the topic before it is '
                             'published (e.g. recorder: a recorder found anyway is waited for)')
    parser.add_argument('--no-wait', action='store_true',
                        help='return once planned_trajectory arrives (do not wait for the arm)')


def _floats(text, what):
    from ..errors import PlanningError
    from ..limits import number
    values = [number(x, what) for x in text.split(',') if x.strip()]
    if not values:
        raise PlanningError(f'{what}: no values given')
    return values


def _fail(text):
    print(f'trajectory-planner send: error: {text}', file=sys.stderr)
    return 1


class _Request:
    """What to send: a goal (``points`` None) or a spec's plan as waypoints ``points`` (t, q,
    qd, qdd), with the spec's limits (None for a goal or when it gives none)."""

    def __init__(self, names, q_goal, points=None, limits=(None, None, None), start=None):
        self.names, self.q_goal, self.points = list(names), list(q_goal), points
        self.vmax, self.amax, self.jmax = limits
        self.start = start


def _request(args):
    """The :class:`_Request` of the command line; PlanningError (exit 2) for bad input."""
    import math

    from ..errors import PlanningError
    from ..kinematics import load_robot
    if (args.spec is None) == (args.goal is None):
        raise PlanningError('give either a SPEC file or --goal')
    for what, v in (('--timeout', args.timeout), ('--settle-timeout', args.settle_timeout),
                    ('--tolerance', args.tolerance), ('--rate', args.rate)):
        if not (math.isfinite(v) and v > 0):
            raise PlanningError(f'{what}: must be a positive number, got {v}')
    if args.max_points < 2:
        raise PlanningError(f'--max-points: must be at least 2, got {args.max_points}')
    if args.goal is not None:
        if args.approach:
            raise PlanningError('--approach: only with a SPEC')
        q = _floats(args.goal, '--goal')
        names = args.joints.split(',') if args.joints else \
            list(load_robot(args.robot or 'lab_3dof').joint_names)
        if len(names) != len(q):
            raise PlanningError(f'--goal: {len(q)} values for {len(names)} joints '
                                f'({", ".join(names)})')
        return _Request(names, q)
    from ..online import waypoints_reproducing
    from ..spec import load_spec, plan_spec
    spec = dict(load_spec(args.spec))
    if args.robot is not None and spec.get('robot') is None:
        spec['robot'] = args.robot
    result = plan_spec(spec)
    for w in result.warnings:
        print(f'trajectory-planner send: warning: {w}', file=sys.stderr)
    traj = result.trajectory
    points = waypoints_reproducing(traj, args.rate, args.max_points, result.vmax, result.amax,
                                   result.jmax)
    return _Request(traj.joint_names, points[1][-1], points,
                    (result.vmax, result.amax, result.jmax), start=points[1][0])


def run(args):
    """Send, wait, summarise; 0 when planned (and settled), 1 otherwise."""
    import os

    req = _request(args)
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from ..ros.discovery import wait_for_graph
    from ..ros.graph import Client

    domain = os.environ.get('ROS_DOMAIN_ID', '0')
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    client = None
    try:
        client = Client(name='tp_send')
        _watch_controller(client)
        topic = 'goal' if req.points is None else 'waypoints'
        pub = client.goal_pub if req.points is None else client.waypoints_pub
        print(f'ROS_DOMAIN_ID={domain}', end=': ', flush=True)
        ok, problem = wait_for_graph(client, pub, topic, args.timeout,
                                     say=lambda line: print(line, flush=True),
                                     required=[n for n in args.wait_for.split(',') if n])
        if not ok:
            return _fail(f'{problem} on ROS_DOMAIN_ID={domain} (is the graph running, with '
                         f'joint_states?)')
        if problem:
            print(f'WARNING: {problem}', flush=True)
        if req.start is not None:
            failed = _to_start(client, req, args)
            if failed:
                return _fail(failed)
        n_diag = len(client.msgs['diagnostics'])
        if req.points is None:
            plan, reason, latency = client.send_goal(req.names, req.q_goal, args.timeout)
        else:
            from ..ros.convert import samples_to_msg
            msg = samples_to_msg(req.names, *req.points)
            plan, reason, latency = client.send_waypoints(msg, args.timeout)
        if plan is None:
            return _fail(reason)
        last = plan.points[-1].time_from_start
        duration = last.sec + last.nanosec * 1e-9
        sent = '' if req.points is None else f' from {len(req.points[0])} points sent'
        print(f'planned: {duration:.3f} s, {len(plan.points)} samples{sent}, answered in '
              f'{latency * 1e3:.1f} ms', flush=True)
        if args.no_wait:
            _acknowledged(pub, topic, args.timeout)
            return 0
        ok = _wait_motion(client, req, plan, duration, args)
        state = client.last_state()
        if state is None:
            return _fail('no joint_states received')
        pos = dict(zip(client.message('joint_states', -1).name, state[0]))
        err = max(abs(pos.get(n, float('nan')) - g) for n, g in zip(req.names, req.q_goal))
        if not ok:
            return _fail(f'the arm did not settle within {duration + args.settle_timeout:.1f} s '
                         f'(max |q - goal| {err:.4g})')
        start = plan.header.stamp.sec + plan.header.stamp.nanosec * 1e-9
        print(f'settled after {client.now() - start:.2f} s (from the plan\'s start): '
              f'max |q - goal| {err:.2e}')
        _acknowledged(pub, topic, args.timeout)
        for line in summary(client, plan, req):
            print(line)
        # through the controller (the planner's default), the goal's result
        results = client.wait(lambda: client.statuses(n_diag, 'execution'), 2.0)
        if results:
            st = results[-1][1]
            print(f'controller: {st.message}')
            status = {kv.key: kv.value for kv in st.values}.get('status')
            if status != 'SUCCEEDED':
                return _fail(f'the controller ended the goal {status}')
        return 0
    finally:
        if client is not None:
            client.close()
        rclpy.try_shutdown()


def _to_start(client, req, args):
    """Check that the arm is at the spec's start, or (``--approach``) move it there; returns a
    problem text or None."""
    state = client.last_state()
    if state is None:
        return 'no joint_states received'
    pos = dict(zip(client.message('joint_states', -1).name, state[0]))
    if any(n not in pos for n in req.names):
        return (f'joint_states name {", ".join(sorted(pos))}, the spec '
                f'{", ".join(req.names)}')
    gap = [abs(pos[n] - s) for n, s in zip(req.names, req.start)]
    j = max(range(len(gap)), key=gap.__getitem__)
    if gap[j] <= args.tolerance:
        return None
    start = ','.join(f'{s:.6g}' for s in req.start)
    if not args.approach:
        return (f'the spec starts at {start} and the arm is not there ({req.names[j]} '
                f'{gap[j]:.4g} off, more than --tolerance {args.tolerance:g}); move it there '
                f'first: --approach, or send --goal {start}')
    print(f'approach: a goal to the spec\'s start {start}', flush=True)
    n_diag = len(client.msgs['diagnostics'])
    plan, reason, _ = client.send_goal(req.names, req.start, args.timeout)
    if plan is None:
        return f'approach: {reason}'
    last = plan.points[-1].time_from_start
    duration = last.sec + last.nanosec * 1e-9
    if not client.wait_settled(req.start, req.names, duration + args.settle_timeout,
                               args.tolerance):
        return f'approach: the arm did not reach the spec\'s start {start}'
    # its result (through the controller), so that the spec's plan's is the next one
    client.wait(lambda: client.statuses(n_diag, 'execution'), 2.0)
    client.spin(0.2)
    return None


def _acknowledged(publisher, topic, timeout):
    """Wait until every subscriber of the message sent (the recorder's too) has acknowledged
    it, so that it is not lost when this process ends; Fast DDS acknowledges at its writer's
    heartbeat, up to 3 s after the message. Prints a WARNING when not within ``timeout`` s."""
    from rclpy.duration import Duration
    if not publisher.wait_for_all_acked(Duration(seconds=timeout)):
        print(f'WARNING: not every subscriber of {topic} acknowledged it within {timeout:g} s',
              flush=True)


def _wait_motion(client, req, plan, duration, args):
    """Wait for the plan's end (a closed path ends where it starts), then for the arm to settle
    at the goal, printing the progress about every second."""
    stamp = plan.header.stamp.sec + plan.header.stamp.nanosec * 1e-9
    deadline = time.monotonic() + duration + args.settle_timeout
    while True:
        left = deadline - time.monotonic()
        t = max(client.now() - stamp, 0.0)
        if t < duration and left > 0:
            client.spin(min(1.0, duration - t, left))
            t = max(client.now() - stamp, 0.0)
            if t < duration:
                print(f'  moving: {t:.1f} of {duration:.1f} s ({100 * t / duration:.0f} %)',
                      flush=True)
            continue
        if client.wait_settled(req.q_goal, req.names, min(1.0, max(left, 0.0)),
                               args.tolerance):
            return True
        if left <= 0:
            return False
        print(f'  settling: {t - duration:.1f} s after the plan\'s end', flush=True)


def _watch_controller(client, controller='sim_arm'):
    """Keep the controller's state (its reference: what the arm is commanded to follow) in
    ``client.ctrl``."""
    from control_msgs.msg import JointTrajectoryControllerState
    from rclpy.qos import qos_profile_sensor_data
    client.ctrl = []
    client.node.create_subscription(JointTrajectoryControllerState,
                                    f'{controller}/controller_state', client.ctrl.append,
                                    qos_profile_sensor_data)


def _commanded(client, plan, stamp, names):
    """(t since ``stamp``, q, qd, qdd) of what the arm was commanded to follow during the plan:
    the controller's reference (controller_state), else the planner's setpoint stream
    (joint_command), else the plan's samples."""
    import numpy as np
    end = stamp + plan.points[-1].time_from_start.sec + plan.points[-1].time_from_start.nanosec \
        * 1e-9
    for key, get in (('ctrl', lambda m: m.reference), ('cmd', lambda m: m.points[0])):
        msgs = getattr(client, 'ctrl', []) if key == 'ctrl' else client.msgs['joint_command']
        rows = []
        for m in msgs:
            t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
            if stamp - 0.1 <= t <= end + 1.0 and list(m.joint_names) == names and \
                    (key == 'ctrl' or len(m.points) == 1):
                p = get(m)
                if len(p.positions) == len(names):
                    rows.append((t - stamp, p.positions, p.velocities, p.accelerations))
        if len(rows) > 2:
            break
    else:
        rows = [(p.time_from_start.sec + p.time_from_start.nanosec * 1e-9, p.positions,
                 p.velocities, p.accelerations) for p in plan.points]
    n = len(names)
    t = np.array([r[0] for r in rows])
    cols = [np.array([r[k] if len(r[k]) == n else np.zeros(n) for r in rows],
                     dtype=float).reshape(len(rows), n) for k in (1, 2, 3)]
    return t, cols


def _run_of(client, plan):
    """A plot.Run of the motion: the commanded stream (:func:`_commanded`), the joint_states
    received (times in s since the plan's start)."""
    import numpy as np
    stamp = plan.header.stamp.sec + plan.header.stamp.nanosec * 1e-9
    names = list(plan.joint_names)
    pt, cols = _commanded(client, plan, stamp, names)
    js_t, js_q, js_qd = [], [], []
    for i in range(len(client.msgs['joint_states'])):
        m = client.message('joint_states', i)
        t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 - stamp
        idx = {n: k for k, n in enumerate(m.name)}
        if t < -1.0 or any(n not in idx for n in names) or len(m.position) != len(m.name):
            continue
        js_t.append(t)
        js_q.append([m.position[idx[n]] for n in names])
        js_qd.append([m.velocity[idx[n]] for n in names] if len(m.velocity) == len(m.name)
                     else [np.nan] * len(names))
    shape = (len(js_t), len(names))
    return Run(names, pt, *cols, np.array(js_t), np.array(js_q).reshape(shape),
               np.array(js_qd).reshape(shape), np.empty(0), np.empty((0, 3)), [], stamp)


def summary(client, plan, req):
    """Summary lines of a motion: commanded (the plan) and actual (joint_states) peaks next to
    the spec's limits, the tracking error, and WARNING lines (tracking, gaps, actual peaks over
    the spec's limits)."""
    import numpy as np
    run = _run_of(client, plan)
    duration = plan.points[-1].time_from_start.sec + plan.points[-1].time_from_start.nanosec \
        * 1e-9
    qd = np.array([p.velocities for p in plan.points], dtype=float)
    qdd = np.array([p.accelerations for p in plan.points], dtype=float)
    cv, ca = (np.abs(a).max(axis=0) if a.ndim == 2 and a.shape[1] == len(run.joint_names)
              else np.full(len(run.joint_names), np.nan) for a in (qd, qdd))
    av, aa = measured_peaks(run, 0.0, duration + 0.5)
    out = ['peaks (commanded | actual' + (', limit' if req.vmax is not None else '')
           + '; actual |qdd|: finite differences of joint_states):']
    for j, n in enumerate(run.joint_names):
        k = req.names.index(n) if n in req.names else None
        lv = '' if req.vmax is None or k is None else f' of {req.vmax[k]:g}'
        la = '' if req.amax is None or k is None else f' of {req.amax[k]:g}'
        out.append(f'  {n}: |qd| {cv[j]:.3f} | {av[j]:.3f}{lv} rad/s, |qdd| {ca[j]:.3f} | '
                   f'{aa[j]:.3f}{la} rad/s^2')
    _, _, rms, mx = tracking(run)
    out.append('tracking error q_cmd - q: ' + ', '.join(
        f'{n} rms {1e3 * r:.3f} max {1e3 * m:.3f} mrad'
        for n, r, m in zip(run.joint_names, rms, mx)))
    # gaps in the joint_states received from the plan's start until the arm settled
    out.extend(stream_warnings(run._replace(js_t=run.js_t[run.js_t >= 0.0],
                                            cmd_t=np.empty(0)), mx))
    for what, lim, peak in (('|qd|', req.vmax, av), ('|qdd|', req.amax, aa)):
        if lim is None:
            continue
        for j, n in enumerate(run.joint_names):
            k = req.names.index(n)
            if peak[j] > lim[k]:
                out.append(f'WARNING: {n} actual {what} {peak[j]:.6g} over the spec\'s limit '
                           f'{lim[k]:g} ({100 * (peak[j] / lim[k] - 1):.2g} % over)')
    return out
