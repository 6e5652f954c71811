"""``trajectory-planner demo``: the whole graph on the lab's motions (what ``make demo`` runs).

Starts planner, sim_arm, kinematics and recorder as separate processes on a domain of their own
(random unless ROS_DOMAIN_ID is set; localhost-only discovery), sends the lab's Task B via
points on ``waypoints`` (q_a = (0, 0, 0) at 0 s, q_b = (-pi/4, pi/2, 0) at 2.5 s,
q_c = (-pi/2, pi/4, 0) at 5 s), then a goal timed from the limits, stops everything with SIGINT
and prints a summary: duration, peak velocity/acceleration/jerk against the limits, tracking RMS
and max error, samples recorded and lost, the count of sim_arm's limit hits (0 expected), and
WARNING lines for what went wrong: tracking error above 5 mrad, gaps in joint_states or in the
commanded stream, sim_arm's limit hits (actual |qdd| next to the commanded), commanded jerk over
the limit, trajectories that reached sim_arm late, and goals the controller did not end
SUCCEEDED (the results of all goals are counted).

The motion is jerk-limited by default: the planner's ``via_method`` is ``scurve`` (Task B at its
times, C2, |jerk| within the robot's limit) and the goal takes the default ``profile`` auto, the
S-curve for a robot with jerk limits. ``--classic`` runs the lab's heuristic cubic and the
time-optimal trapezoid instead (acceleration steps: infinite jerk), for comparison. The bag, the
plot and the node logs are written under ``runs/<UTC timestamp>/``. Every wait is bounded; a
graph that fails exits with code 1.

``--scenario circle`` runs the lab's Task C circle instead: three turns of the end effector about
task_space.LAB_CIRCLE's centre, the angle accelerating at 2 pi/25 rad/s^2 to 2 pi/5 rad/s,
cruising and braking to rest (switches at 5 s and 15 s, 20 s in all; ``--speed F`` runs it F
times faster: velocity x F, acceleration x F^2; ``--speed fastest`` times it with the fastest
motion along the path within the robot's joint limits, ``time_law: time_optimal``, 6.14 s). The
circle is mapped to joint space with
``task_space.plan_path`` (IK along the path) before the graph starts, the arm is sent to the
circle's start with a goal, then the joint trajectory goes to the planner as ``waypoints`` with
positions, velocities and accelerations (``--waypoint-rate`` Hz samples, piecewise quintic in
the planner; the final acceleration is sent as 0, the planner's rule for the last point, where
the law itself steps from braking to rest). With ``--speed fastest`` the samples go as untimed
waypoints (all times 0) and the planner times them with its time-optimal law along the path
(its ``untimed_via_method``): interpolating the bang-bang law's samples with quintics would
overshoot its accelerations. ``--control-mode operational`` runs sim_arm with the
operational-space controller. The summary adds the end-effector tracking error and the plot shows
the commanded (FK of joint_command) and actual (ee_pose) paths in x/y and the circle's angle
theta(t) with its time law's switching times.

``--live`` also starts the ``view`` node (``trajectory-planner view``) in the demo's domain:
open ``ws://127.0.0.1:PORT`` (``--port``, default 8765) in Foxglove while the demo runs.
"""

import importlib.util
import math
import os
import sys
import time
from pathlib import Path

NODES = ('planner', 'sim_arm', 'kinematics', 'recorder')
TASK_B = ((0.0, (0.0, 0.0, 0.0)),
          (2.5, (-math.pi / 4, math.pi / 2, 0.0)),
          (5.0, (-math.pi / 2, math.pi / 4, 0.0)))
GOAL = (math.pi / 4, -math.pi / 3, math.pi / 2)


class DemoError(RuntimeError):
    """The graph did not do what the demo needs (message says what and where to look)."""


def add_arguments(parser):
    """Declare the options of ``demo``."""
    parser.add_argument('--runs-dir', default='runs', help='parent of the run directory (runs)')
    parser.add_argument('--params-file', default=None,
                        help='parameter file for the graph (default: config/params.yaml)')
    parser.add_argument('--startup-timeout', type=float, default=30.0,
                        help='s to wait for the graph to come up (default 30)')
    parser.add_argument('--no-plot', action='store_true', help='skip the PNG')
    parser.add_argument('--scenario', choices=('lab', 'circle'), default='lab',
                        help='lab: Task B via points then a limit-timed goal (default); circle: '
                             'the lab\'s three end-effector circles (20 s)')
    parser.add_argument('--control-mode', choices=('joint', 'operational'), default=None,
                        help='sim_arm control_mode (default: the params file\'s, joint)')
    parser.add_argument('--speed', type=_speed, default=1.0,
                        help='circle: time scale F (velocity x F, acceleration x F^2, '
                             'duration 20/F s; default 1), or "fastest": the time-optimal '
                             'law along the path within the joint limits')
    parser.add_argument('--waypoint-rate', type=float, default=25.0,
                        help='circle: Hz of the joint samples sent as waypoints (default 25)')
    parser.add_argument('--classic', action='store_true',
                        help='lab scenario: the heuristic cubic (Task B) and the trapezoid (the '
                             'goal) instead of the jerk-limited S-curves')
    parser.add_argument('--nodes', default=','.join(NODES),
                        help='comma-separated nodes to start (default: all four; the recorder '
                             'is needed for the summary)')
    parser.add_argument('--live', action='store_true',
                        help='also serve the graph to Foxglove (the view node) while it runs')
    parser.add_argument('--port', type=int, default=8765,
                        help='--live: TCP port on 127.0.0.1 (default 8765)')


def _speed(text):
    """--speed: 'fastest' or a number (validated by :func:`circle_plan`)."""
    return 'fastest' if text == 'fastest' else float(text)


def _waypoints_msg(client, names, points):
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectoryPoint
    msg = client.JointTrajectory()
    msg.joint_names = list(names)
    for t, q in points:
        sec = int(math.floor(t))
        msg.points.append(JointTrajectoryPoint(
            positions=[float(x) for x in q],
            time_from_start=Duration(sec=sec, nanosec=int(round((t - sec) * 1e9)))))
    return msg


def circle_plan(speed=1.0, robot=None):
    """TaskPlan of the lab circle (task_space.LAB_CIRCLE) at time scale ``speed``.

    speed 1 is task_space.lab_circle_plan's law: LSPB on the angle with 2 pi/25 rad/s^2 and
    2 pi/5 rad/s (20 s); speed F multiplies the velocity by F and the acceleration by F^2;
    speed 'fastest' is the time-optimal law along the IK samples of the circle within the
    robot's joint limits (``time_law='time_optimal'``).
    """
    import numpy as np

    from .. import task_space as ts
    from ..kinematics import load_robot
    fastest = speed == 'fastest'
    if not fastest and not (math.isfinite(speed) and speed > 0):
        raise ValueError(f'--speed: must be a positive number or "fastest", got {speed}')
    robot = load_robot(ts.LAB_CIRCLE['robot']) if robot is None else robot
    if speed == 1.0:
        return ts.lab_circle_plan(robot=robot)
    q0 = np.array(ts.LAB_CIRCLE['start']['positions'], dtype=float)
    circ = ts.CirclePath(ts.LAB_CIRCLE['center'], ts.LAB_CIRCLE['normal'], robot.fk(q0)[:3, 3],
                         turns=ts.LAB_CIRCLE['turns'])
    if fastest:
        return ts.plan_path(robot, q0, circ, time_law='time_optimal')
    return ts.plan_path(robot, q0, circ, time_law='lspb', path_velocity=speed * 2 * np.pi / 5,
                        path_acceleration=speed ** 2 * 2 * np.pi / 25)


def circle_waypoints(plan, rate):
    """(t, q, qd, qdd) samples of the plan's joint trajectory at ``rate`` Hz (t from 0; the end
    is included; last qd, qdd sent as exactly 0, the planner's at-rest rule for the last point)."""
    import numpy as np
    tr = plan.trajectory
    n = max(int(math.ceil(tr.duration * rate)), 1)
    t = tr.t0 + np.linspace(0.0, tr.duration, n + 1)
    q, qd, qdd = tr.position(t), tr.velocity(t), tr.acceleration(t)
    qd[-1] = 0.0
    qdd[-1] = 0.0
    qd[0] = 0.0
    qdd[0] = 0.0
    return t - tr.t0, q, qd, qdd


def _full_waypoints_msg(client, names, t, q, qd, qdd):
    from trajectory_msgs.msg import JointTrajectoryPoint

    from ..ros.convert import sec_to_duration
    msg = client.JointTrajectory()
    msg.joint_names = list(names)
    msg.points = [JointTrajectoryPoint(positions=q[k].tolist(), velocities=qd[k].tolist(),
                                       accelerations=qdd[k].tolist(),
                                       time_from_start=sec_to_duration(float(t[k])))
                  for k in range(len(t))]
    return msg


def _check_alive(graph, where):
    dead = graph.dead()
    if dead:
        name, code = next(iter(dead.items()))
        tail = graph.log_tail(name, 8)
        raise DemoError(f'{where}: node {name} exited with code {code}; its log '
                        f'({graph.log_dir / (name + ".log")}) ends with:\n{tail}')


def _motion(client, graph, what, send, q_goal, names, settle_timeout):
    """Send one motion, wait for the plan and for the arm to settle; returns (plan msg, s)."""
    _check_alive(graph, what)
    t0 = time.monotonic()
    plan, reason, _ = send()
    if plan is None:
        raise DemoError(f'{what}: the planner did not plan it: {reason}')
    last = plan.points[-1].time_from_start
    duration = last.sec + last.nanosec * 1e-9
    print(f'  {what}: planned {duration:.3f} s, {len(plan.points)} samples', flush=True)
    client.spin(max(0.0, duration - (time.monotonic() - t0)))   # a closed path ends at its start
    if not client.wait_settled(q_goal, names, duration + settle_timeout, tol=2e-3):
        _check_alive(graph, what)
        state = client.last_state()
        raise DemoError(f'{what}: the arm did not settle at {list(q_goal)} within '
                        f'{duration + settle_timeout:.1f} s (last joint_states: '
                        f'{None if state is None else list(state[0])})')
    return plan, time.monotonic() - t0


def _summary(bag, run_dir, names, vmax, amax, wall, plot, robot=None, circle=None,
             control_mode=None, jmax=None):
    from ..bag import bag_info
    from .plot import plot_run
    from .run_data import commanded_jerk, load_run, tracking

    info = bag_info(bag)
    run = load_run(bag)
    import numpy as np
    lines = []
    motion = (run.cmd_t[-1] - run.cmd_t[0]) if run.cmd_t.size else 0.0
    lines.append(f'duration: {wall:.1f} s wall, {motion:.2f} s of commanded motion')
    pv = np.abs(run.cmd_qd).max(axis=0) if run.cmd_t.size else np.zeros(len(names))
    pa = np.abs(run.cmd_qdd).max(axis=0) if run.cmd_t.size else np.zeros(len(names))
    av = np.nanmax(np.abs(run.js_qd), axis=0)
    jerk = commanded_jerk(run)[1]           # finite differences: never above the true peak
    pj = np.abs(jerk).max(axis=0) if jerk.size else np.zeros(len(names))
    lines.append('peaks (commanded | actual) vs limits' + (
        '' if jmax is None else ' (|jerk|: commanded, finite differences of its qdd)') + ':')
    for j, n in enumerate(run.joint_names):
        k = names.index(n)
        jerk = '' if jmax is None else (f', |jerk| {pj[j]:.1f} of {jmax[k]:g} rad/s^3 '
                                        f'({100 * pj[j] / jmax[k]:.1f} %)')
        lines.append(f'  {n}: |qd| {pv[j]:.3f} | {av[j]:.3f} of {vmax[k]:g} rad/s '
                     f'({100 * pv[j] / vmax[k]:.1f} %), |qdd| {pa[j]:.3f} of {amax[k]:g} '
                     f'rad/s^2 ({100 * pa[j] / amax[k]:.1f} %){jerk}')
    _, _, rms, mx = tracking(run)
    lines.append('tracking error q_cmd - q: ' + ', '.join(
        f'{n} rms {1e3 * r:.3f} max {1e3 * m:.3f} mrad'
        for n, r, m in zip(run.joint_names, rms, mx)))
    lines.extend(_warnings(bag, run, mx, amax, names))
    if jmax is not None:
        # the 50 Hz reference's stamps, as float seconds since the epoch, resolve ~0.2 us (1e-5
        # of an interval); a trapezoid's corner shows as 3.6 rad/s^2 / 20 ms, 4.5 x the limit
        over_j = [n for j, n in enumerate(run.joint_names)
                  if pj[j] > jmax[names.index(n)] * (1 + 1e-4)]
        if over_j:
            lines.append(f'WARNING: commanded jerk over the limit on {", ".join(over_j)} (a law '
                         f'whose acceleration steps: only scurve plans are jerk-limited)')
    counts = {t['name']: t['count'] for t in info['topics']}
    rec = info.get('recorder') or {}
    lost = rec.get('lost')
    lines.append(f'recorded: {info["message_count"]} messages ('
                 + ', '.join(f'{k} {v}' for k, v in sorted(counts.items())) + '); lost: '
                 + ('unknown' if lost is None else str(lost))
                 + ('' if info['complete'] else ' (bag NOT complete)'))
    if circle is not None:
        from .run_data import commanded_ee, ee_tracking
        # the circle's plan
        start, dur = (run.plans[-1].start, run.plans[-1].duration) if run.plans else (0.0, 0.0)
        trk = ee_tracking(run, robot)
        if trk is not None:
            on = (trk[0] >= start) & (trk[0] <= start + dur)
            if on.any():
                e = trk[1][on]
                lines.append(f'circle: EE tracking |FK(q_cmd) - FK(q)| '
                             f'({control_mode or "joint"} control): rms '
                             f'{1e3 * np.sqrt(np.mean(e ** 2)):.3f} mm, max {1e3 * e.max():.3f} '
                             f'mm')
        x = commanded_ee(run, robot)
        if x is not None:
            c = np.asarray(circle.path.center, dtype=float)
            r = float(np.linalg.norm(circle.ee_desired(circle.trajectory.t0)[0] - c))
            ring = np.abs(np.linalg.norm(x[:, :2] - c[:2], axis=1) - r)
            on = (run.cmd_t >= start) & (run.cmd_t <= start + dur)
            if on.any():
                lines.append(f'circle: commanded EE off the circle (radius {r:.4f} m): max '
                             f'{1e3 * ring[on].max():.4f} mm over {dur:.2f} s')
    lines.append(f'bag: {bag}')
    png = None
    if plot:
        png = str(Path(run_dir) / 'plot.png')
        what = ('Task B via points, then a goal' if circle is None else
                f'the lab circle (three turns, {circle.info.get("time_law", "lspb")} law)')
        plot_run(run, png, title=f'trajectory-planner demo: {what}', robot=robot)
        lines.append(f'plot: {png}')
    over = [n for j, n in enumerate(run.joint_names)
            if pv[j] > vmax[names.index(n)] * (1 + 1e-6) or
            pa[j] > amax[names.index(n)] * (1 + 1e-6)]
    return lines, over, lost, info['complete']


def _warnings(bag, run, track_max, amax, names):
    """Summary lines that say what went wrong: tracking error over plot.TRACKING_WARN, gaps in
    joint_states and in the commanded stream (plot.stream_warnings), sim_arm's limit hits (with
    the actual qdd next to the commanded), late trajectories, and the controller's results of
    the goals."""
    import numpy as np

    from ..bag import read_messages
    from ..cdr import decode_diagnostics
    from .plot import measured_peaks, stream_warnings
    out = stream_warnings(run, track_max)
    results, limits, late, limited_steps = {}, [], [], None
    for m in read_messages(bag):
        if m.type_name != 'diagnostic_msgs/msg/DiagnosticArray':
            continue
        for st in decode_diagnostics(m.data)[1]:
            if st.name == 'planner: execution':
                results.setdefault(st.values.get('status', '?'), []).append(st.message)
            elif st.name == 'sim_arm: limits' and st.level:
                limits.append(st.message)
            elif st.name == 'sim_arm: trajectory' and st.level:
                late.append(st.message)
            elif st.name == 'sim_arm: loop' and 'limited_steps' in st.values:
                limited_steps = st.values['limited_steps']      # a running count: the last
    if results:
        out.append('controller results: ' + ', '.join(f'{k} {len(v)}'
                                                      for k, v in sorted(results.items())))
        for k, v in sorted(results.items()):
            if k != 'SUCCEEDED' and not all('preempted' in x for x in v):
                out.append(f'WARNING: {v[-1]}')
    out.append(f'sim_arm limit hits: {len(limits)} reports'
               + ('' if limited_steps is None else f', {limited_steps} control steps limited')
               + ' (0 expected)')
    if limits:
        qdd = measured_peaks(run)[1]
        pa = np.abs(run.cmd_qdd).max(axis=0) if run.cmd_t.size else np.zeros(len(qdd))
        out.append(f'WARNING: sim_arm limits changed the motion {len(limits)} times (e.g. '
                   f'{limits[0]}); |qdd| actual vs commanded: ' + ', '.join(
                       f'{n} {a:.2f} vs {c:.2f} (limit {amax[names.index(n)]:g})'
                       for n, a, c in zip(run.joint_names, qdd, pa)))
    if late:
        out.append(f'WARNING: {len(late)} trajectories reached sim_arm after their start time '
                   f'(e.g. {late[0]})')
    return out


def run(args):
    """Run the demo; 0 on success, 1 when the graph fails."""
    nodes = [n.strip() for n in args.nodes.split(',') if n.strip()]
    if args.live and 'view' not in nodes:
        nodes.append('view')
    if 'recorder' not in nodes or 'planner' not in nodes or 'sim_arm' not in nodes:
        print('trajectory-planner demo: error: --nodes needs planner, sim_arm and recorder',
              file=sys.stderr)
        return 1
    missing = [n for n in nodes
               if importlib.util.find_spec(f'trajectory_planner.ros.{n}') is None]
    if missing:
        print(f'trajectory-planner demo: error: node module(s) missing: '
              f'{", ".join("trajectory_planner/ros/" + m + ".py" for m in missing)}',
              file=sys.stderr)
        return 1
    from ..ros.graph import Graph, default_params_file, private_env

    params_file = args.params_file or default_params_file()
    if params_file is None or not Path(params_file).exists():
        print(f'trajectory-planner demo: error: no parameter file ({params_file})',
              file=sys.stderr)
        return 1
    stamp = time.strftime('%Y%m%d_%H%M%S', time.gmtime())
    run_dir = Path(args.runs_dir) / stamp
    k = 1
    while run_dir.exists():
        run_dir = Path(args.runs_dir) / f'{stamp}_{k}'
        k += 1
    run_dir.mkdir(parents=True)
    bag = str(run_dir / 'bag')
    env = private_env()
    os.environ.update({k: env[k] for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')})
    os.environ.pop('ROS_LOCALHOST_ONLY', None)

    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from ..kinematics import load_robot
    robot_name = 'lab_3dof'
    robot = load_robot(robot_name)
    names = list(robot.joint_names)
    vmax = [float(v) for v in robot.limits.velocity]
    amax = [float(a) for a in robot.limits.acceleration]
    jmax = None if robot.limits.jerk is None else [float(j) for j in robot.limits.jerk]

    circle = None
    if args.scenario == 'circle':
        try:
            if not (math.isfinite(args.waypoint_rate) and args.waypoint_rate > 0):
                raise ValueError(f'--waypoint-rate: must be a positive number, got '
                                 f'{args.waypoint_rate}')
            circle = circle_plan(args.speed, robot)
            wp = circle_waypoints(circle, args.waypoint_rate)
        except ValueError as exc:
            print(f'trajectory-planner demo: error: the circle: {exc}', file=sys.stderr)
            return 1
    node_params = {'recorder': {'output': bag}, 'view': {'port': args.port},
                   'planner': ({'profile': 'trapezoidal', 'via_method': 'cubic'}
                               if args.classic else {'via_method': 'scurve'})}
    if args.control_mode is not None:
        node_params['sim_arm'] = {'control_mode': args.control_mode}
    if circle is not None:
        # the arm starts on the circle (the lab's start; q = 0 is a stretched-arm singularity,
        # no place to start operational-space control from)
        node_params.setdefault('sim_arm', {})['initial_positions'] = wp[1][0].tolist()
    print(f'demo: ROS_DOMAIN_ID={env["ROS_DOMAIN_ID"]} (localhost only), run directory '
          f'{run_dir}', flush=True)
    if 'view' in nodes:
        print(f'  live view: Foxglove -> Open connection -> Foxglove WebSocket -> '
              f'ws://127.0.0.1:{args.port}', flush=True)
    wall0 = time.monotonic()
    graph = Graph(nodes, params_file=params_file, params=node_params,
                  env=env, log_dir=run_dir / 'logs')
    client = None
    failure = None
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    try:
        graph.start()
        client = _make_client()
        deadline = time.monotonic() + args.startup_timeout
        # planner and recorder both subscribed to goal/waypoints; planner has joint_states
        while not client.wait_ready(timeout=0.5, subscribers=2):
            _check_alive(graph, 'start-up')
            if time.monotonic() > deadline:
                raise DemoError(f'start-up: the graph was not ready within '
                                f'{args.startup_timeout:g} s (logs in {run_dir / "logs"})')
        client.spin(0.5)                  # let the recorder finish subscribing everything
        print(f'  graph up in {time.monotonic() - wall0:.1f} s: {", ".join(nodes)}', flush=True)
        if circle is None:
            _motion(client, graph, 'Task B waypoints',
                    lambda: client.send_waypoints(_waypoints_msg(client, names, TASK_B)),
                    TASK_B[-1][1], names, 5.0)
            _motion(client, graph, 'limit-timed goal',
                    lambda: client.send_goal(names, GOAL), GOAL, names, 5.0)
        else:
            q_start = wp[1][0].tolist()
            _motion(client, graph, 'to the circle\'s start',
                    lambda: client.send_goal(names, q_start), q_start, names, 5.0)
            client.spin(0.3)
            if args.speed == 'fastest':
                # untimed (all times 0): the planner times them along the path (time-optimal)
                msg = _waypoints_msg(client, names, [(0.0, q) for q in wp[1]])
                what = (f'circle ({len(msg.points)} untimed waypoints, the planner\'s '
                        f'time-optimal law; {circle.trajectory.duration:.3f} s offline)')
            else:
                msg = _full_waypoints_msg(client, names, *wp)
                what = f'circle ({len(msg.points)} waypoints with velocities and accelerations)'
            _motion(client, graph, what, lambda: client.send_waypoints(msg, timeout=10.0),
                    wp[1][-1].tolist(), names, 5.0)
        client.spin(0.3)
    except DemoError as exc:
        failure = str(exc)
    finally:
        if client is not None:
            client.close()
        rclpy.try_shutdown()
        codes = graph.stop(timeout=5.0)
    bad_exit = {n: c for n, c in codes.items() if c not in (0, -2, 130)}
    if failure is None and bad_exit:
        # a node killed for not stopping has its stacks at the end of its log (Graph.stop)
        tails = ''.join(f'\n{n}.log ends with:\n{graph.log_tail(n, 40)}' for n in bad_exit)
        failure = f'shutdown: nodes exited with {bad_exit} (logs in {run_dir / "logs"}){tails}'
    if failure is not None:
        print(f'trajectory-planner demo: error: {failure}', file=sys.stderr)
        return 1
    try:
        lines, over, lost, complete = _summary(bag, run_dir, names, vmax, amax,
                                               time.monotonic() - wall0, not args.no_plot,
                                               robot=robot, circle=circle,
                                               control_mode=args.control_mode, jmax=jmax)
    except (OSError, ValueError, RuntimeError) as exc:
        print(f'trajectory-planner demo: error: reading the bag {bag}: {exc}', file=sys.stderr)
        return 1
    print('summary:')
    for line in lines:
        print('  ' + line)
    if over:
        print(f'trajectory-planner demo: error: limits exceeded on {over}', file=sys.stderr)
        return 1
    if not complete or lost:
        print(f'trajectory-planner demo: error: the bag is incomplete or lost messages '
              f'({lost})', file=sys.stderr)
        return 1
    return 0


def _make_client():
    from ..ros.graph import Client
    return Client(name='demo_client')
