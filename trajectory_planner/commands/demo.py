"""``trajectory-planner demo``: the whole graph on the lab's motions (what ``make demo`` runs).

Starts planner, sim_arm, kinematics and recorder as separate processes on a domain of their own
(random unless ROS_DOMAIN_ID is set; localhost-only discovery), sends the lab's Task B via
points on ``waypoints`` (q_a = (0, 0, 0) at 0 s, q_b = (-pi/4, pi/2, 0) at 2.5 s,
q_c = (-pi/2, pi/4, 0) at 5 s), then a goal timed from the limits, stops everything with SIGINT
and prints a summary: duration, peak velocity/acceleration against the limits, tracking RMS and
max error, samples recorded and lost. The bag, the plot and the node logs are written under
``runs/<UTC timestamp>/``. Every wait is bounded; a graph that fails exits with code 1.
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
    parser.add_argument('--nodes', default=','.join(NODES),
                        help='comma-separated nodes to start (default: all four; the recorder '
                             'is needed for the summary)')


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
    if not client.wait_settled(q_goal, names, duration + settle_timeout, tol=2e-3):
        _check_alive(graph, what)
        state = client.last_state()
        raise DemoError(f'{what}: the arm did not settle at {list(q_goal)} within '
                        f'{duration + settle_timeout:.1f} s (last joint_states: '
                        f'{None if state is None else list(state[0])})')
    return plan, time.monotonic() - t0


def _summary(bag, run_dir, names, vmax, amax, wall, plot):
    from ..bag import bag_info
    from .plot import load_run, plot_run, tracking

    info = bag_info(bag)
    run = load_run(bag)
    import numpy as np
    lines = []
    motion = (run.cmd_t[-1] - run.cmd_t[0]) if run.cmd_t.size else 0.0
    lines.append(f'duration: {wall:.1f} s wall, {motion:.2f} s of commanded motion')
    pv = np.abs(run.cmd_qd).max(axis=0) if run.cmd_t.size else np.zeros(len(names))
    pa = np.abs(run.cmd_qdd).max(axis=0) if run.cmd_t.size else np.zeros(len(names))
    av = np.nanmax(np.abs(run.js_qd), axis=0)
    lines.append('peaks (commanded | actual) vs limits:')
    for j, n in enumerate(run.joint_names):
        k = names.index(n)
        lines.append(f'  {n}: |qd| {pv[j]:.3f} | {av[j]:.3f} of {vmax[k]:g} rad/s '
                     f'({100 * pv[j] / vmax[k]:.1f} %), |qdd| {pa[j]:.3f} of {amax[k]:g} '
                     f'rad/s^2 ({100 * pa[j] / amax[k]:.1f} %)')
    _, _, rms, mx = tracking(run)
    lines.append('tracking error q_cmd - q: ' + ', '.join(
        f'{n} rms {1e3 * r:.3f} max {1e3 * m:.3f} mrad'
        for n, r, m in zip(run.joint_names, rms, mx)))
    counts = {t['name']: t['count'] for t in info['topics']}
    rec = info.get('recorder') or {}
    lost = rec.get('lost')
    lines.append(f'recorded: {info["message_count"]} messages ('
                 + ', '.join(f'{k} {v}' for k, v in sorted(counts.items())) + '); lost: '
                 + ('unknown' if lost is None else str(lost))
                 + ('' if info['complete'] else ' (bag NOT complete)'))
    lines.append(f'bag: {bag}')
    png = None
    if plot:
        png = str(Path(run_dir) / 'plot.png')
        plot_run(run, png, title='trajectory-planner demo: Task B via points, then a goal')
        lines.append(f'plot: {png}')
    over = [n for j, n in enumerate(run.joint_names)
            if pv[j] > vmax[names.index(n)] * (1 + 1e-6) or
            pa[j] > amax[names.index(n)] * (1 + 1e-6)]
    return lines, over, lost, info['complete']


def run(args):
    """Run the demo; 0 on success, 1 when the graph fails."""
    nodes = [n.strip() for n in args.nodes.split(',') if n.strip()]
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

    print(f'demo: ROS_DOMAIN_ID={env["ROS_DOMAIN_ID"]} (localhost only), run directory '
          f'{run_dir}', flush=True)
    wall0 = time.monotonic()
    graph = Graph(nodes, params_file=params_file, params={'recorder': {'output': bag}},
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
        _motion(client, graph, 'Task B waypoints',
                lambda: client.send_waypoints(_waypoints_msg(client, names, TASK_B)),
                TASK_B[-1][1], names, 5.0)
        _motion(client, graph, 'limit-timed goal',
                lambda: client.send_goal(names, GOAL), GOAL, names, 5.0)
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
        failure = f'shutdown: nodes exited with {bad_exit} (logs in {run_dir / "logs"})'
    if failure is not None:
        print(f'trajectory-planner demo: error: {failure}', file=sys.stderr)
        return 1
    try:
        lines, over, lost, complete = _summary(bag, run_dir, names, vmax, amax,
                                               time.monotonic() - wall0, not args.no_plot)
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
