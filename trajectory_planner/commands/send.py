"""``trajectory-planner send [SPEC] [--goal Q1,Q2,...]``: drive the running graph.

Publishes a goal (``--goal``, on ``goal``) or the waypoints of a plan spec (the ``plan``
command's YAML/JSON format, on ``waypoints``; waypoint times are sent as ``time_from_start``,
no times = the planner times them from the limits) to the graph on the current ROS_DOMAIN_ID,
waits for ``planned_trajectory`` and for the arm (``joint_states``) to settle at the last point,
and prints a summary with the controller's result of the goal (``planner: execution`` on
/diagnostics: SUCCEEDED, or ABORTED with the error code and reason, which exits 1). The
planner's own parameters (profile, via_method, limits) decide how it is planned; a spec's
``profile`` and ``limits`` are not sent. Exit code 1 when the planner rejects the request (its
reason is printed) or nothing answers in time.

Example (with ``trajectory-planner demo``'s graph, or the nodes started by hand)::

    ROS_DOMAIN_ID=42 trajectory-planner send --goal 0.5,-0.3,1.0
    ROS_DOMAIN_ID=42 trajectory-planner send config/task_b.yaml
"""

import math
import sys
import time


def add_arguments(parser):
    """Declare the options of ``send``."""
    parser.add_argument('spec', nargs='?', metavar='SPEC',
                        help="plan spec (YAML/JSON, '-' for stdin) whose waypoints are sent")
    parser.add_argument('--goal', metavar='Q1,Q2,...', help='goal positions (robot joint order)')
    parser.add_argument('--joints', metavar='NAME,...',
                        help='joint names for --goal (default: the robot\'s)')
    parser.add_argument('--robot', default=None,
                        help='robot for the joint names (default: the spec\'s, else lab_3dof)')
    parser.add_argument('--timeout', type=float, default=10.0,
                        help='s to wait for the planner to be up and to answer (default 10)')
    parser.add_argument('--settle-timeout', type=float, default=5.0,
                        help='s after the planned duration to wait for the arm (default 5)')
    parser.add_argument('--tolerance', type=float, default=2e-3,
                        help='settled when every joint is this close to the goal (default 2e-3)')
    parser.add_argument('--no-wait', action='store_true',
                        help='return once planned_trajectory arrives (do not wait for the arm)')


def _floats(text, what):
    from ..errors import PlanningError
    try:
        values = [float(x) for x in text.split(',') if x.strip()]
    except ValueError:
        raise PlanningError(f'{what}: expected comma-separated numbers, got {text!r}') from None
    if not values:
        raise PlanningError(f'{what}: no values given')
    return values


def _request(args):
    """('goal', names, q) or ('waypoints', names, times or None, Q, V or None)."""
    from ..errors import PlanningError
    from ..kinematics import load_robot
    if (args.spec is None) == (args.goal is None):
        raise PlanningError('give either a SPEC file or --goal')
    if args.goal is not None:
        q = _floats(args.goal, '--goal')
        names = args.joints.split(',') if args.joints else \
            list(load_robot(args.robot or 'lab_3dof').joint_names)
        if len(names) != len(q):
            raise PlanningError(f'--goal: {len(q)} values for {len(names)} joints '
                                f'({", ".join(names)})')
        return ('goal', names, q)
    from ..spec import load_spec, parse_waypoints
    spec = load_spec(args.spec)
    if 'waypoints' not in spec:
        raise PlanningError('waypoints: missing (send needs a joint-space spec with waypoints)')
    names = spec.get('joint_names')
    if names is None:
        robot = args.robot or spec.get('robot') or 'lab_3dof'
        names = list(load_robot(robot).joint_names)
    wp = parse_waypoints(spec['waypoints'], n=len(names))
    V = None
    if all(v is not None for v in wp.qd):
        V = [list(map(float, v)) for v in wp.qd]
    return ('waypoints', list(names), None if wp.times is None else list(map(float, wp.times)),
            [list(map(float, q)) for q in wp.q], V)


def _waypoints_msg(names, times, Q, V):
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    msg = JointTrajectory(joint_names=list(names))
    for i, q in enumerate(Q):
        t = 0.0 if times is None else times[i]
        sec = int(math.floor(t))
        pt = JointTrajectoryPoint(positions=q, time_from_start=Duration(
            sec=sec, nanosec=int(round((t - sec) * 1e9))))
        if V is not None:
            pt.velocities = V[i]
        msg.points.append(pt)
    return msg


def run(args):
    """Send, wait, summarise; 0 when planned (and settled), 1 otherwise."""
    import os

    req = _request(args)
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from ..ros.graph import Client

    domain = os.environ.get('ROS_DOMAIN_ID', '0')
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    client = None
    try:
        client = Client(name='tp_send', keep_commands=False)
        if not client.wait_ready(timeout=args.timeout):
            print(f'trajectory-planner send: error: no planner ready on ROS_DOMAIN_ID={domain} '
                  f'within {args.timeout:g} s (is the graph running, with joint_states?)',
                  file=sys.stderr)
            return 1
        n_diag = len(client.msgs['diagnostics'])
        if req[0] == 'goal':
            _, names, q_goal = req
            plan, reason, latency = client.send_goal(names, q_goal, timeout=args.timeout)
        else:
            _, names, times, Q, V = req
            q_goal = Q[-1]
            plan, reason, latency = client.send_waypoints(_waypoints_msg(names, times, Q, V),
                                                          timeout=args.timeout)
        if plan is None:
            print(f'trajectory-planner send: error: {reason}', file=sys.stderr)
            return 1
        last = plan.points[-1].time_from_start
        duration = last.sec + last.nanosec * 1e-9
        peaks = [max(abs(p.velocities[j]) for p in plan.points if len(p.velocities))
                 if any(len(p.velocities) for p in plan.points) else float('nan')
                 for j in range(len(plan.joint_names))]
        print(f'planned: {duration:.3f} s, {len(plan.points)} samples, answered in '
              f'{latency * 1e3:.1f} ms')
        print('peak |qd|: ' + ', '.join(f'{n} {v:.3f}' for n, v in zip(plan.joint_names, peaks)))
        if args.no_wait:
            return 0
        t0 = time.monotonic()
        ok = client.wait_settled(q_goal, names, duration + args.settle_timeout, args.tolerance)
        state = client.last_state()
        if state is None:
            print('trajectory-planner send: error: no joint_states received', file=sys.stderr)
            return 1
        pos = dict(zip(client.msgs['joint_states'][-1].name, state[0]))
        err = max(abs(pos.get(n, float('nan')) - g) for n, g in zip(names, q_goal))
        if not ok:
            print(f'trajectory-planner send: error: the arm did not settle within '
                  f'{duration + args.settle_timeout:.1f} s (max |q - goal| {err:.4g})',
                  file=sys.stderr)
            return 1
        print(f'settled after {time.monotonic() - t0:.2f} s: max |q - goal| {err:.2e}')
        # through the controller (the planner's default), the goal's result
        results = client.wait(lambda: client.statuses(n_diag, 'execution'), 2.0)
        if results:
            st = results[-1][1]
            print(f'controller: {st.message}')
            status = {kv.key: kv.value for kv in st.values}.get('status')
            if status != 'SUCCEEDED':
                print(f'trajectory-planner send: error: the controller ended the goal {status}',
                      file=sys.stderr)
                return 1
        return 0
    finally:
        if client is not None:
            client.close()
        rclpy.try_shutdown()
