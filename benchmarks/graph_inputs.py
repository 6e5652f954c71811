"""Section 7 of benchmarks/graph.py: the planner's joint_command stream (``execution: stream``,
200 Hz, from its own thread) while inputs of every size arrive, lab_3dof.

Gaps between consecutive joint_command stamps (the planner's clock when it evaluated each
setpoint, so this process's own delays do not count), max / p99 / count over 20 ms, in three
windows of the same graph:

* reference: the stream holding the arm with no input arriving;
* the seeded malformed messages of ``trajectory_planner.ros.fuzz`` (every input topic, counts
  at and past every limit, up to 6 MB), each sent when the previous one was answered; the
  gaps over 20 ms are attributed to the message sent last before them;
* ``planner/plan`` service calls planning config/circle_time_optimal.yaml (the time-optimal
  circle, ~0.5 s of planning each) back to back.

    .venv/bin/python benchmarks/graph.py --inputs-only
"""

import pathlib
import time
from collections import Counter

import numpy as np

from trajectory_planner.ros import fuzz
from trajectory_planner.ros.graph import Client, Graph

NAMES = ['joint1', 'joint2', 'joint3']
Q_HOME = [0.2, 0.6, -0.4]
TARGET = 0.02                     # s, the largest gap allowed in the stream


def _gaps(client, n0, t0, t1):
    stamps = np.array([client.stamp('joint_command', k)
                       for k in range(n0, len(client.msgs['joint_command']))])
    inside = stamps[(stamps >= t0) & (stamps <= t1)]
    return inside, np.diff(inside)


def _figures(gaps):
    if gaps.size == 0:
        return 'no joint_command'
    return (f'max {1e3 * gaps.max():.1f} p99 {1e3 * np.percentile(gaps, 99):.1f} ms, '
            f'{int((gaps > TARGET).sum())}/{gaps.size} > 20 ms')


def run(env, line, plan_calls=5, realtime_priority=0):
    """Print the section's lines (``line(name, ours, reference, target)``); the planner's
    joint_command thread at SCHED_FIFO ``realtime_priority`` when > 0."""
    import rclpy
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState
    from trajectory_planner_interfaces.srv import PlanTrajectory

    from trajectory_planner.kinematics import load_robot

    robot = load_robot('lab_3dof')
    reach = robot.fk(np.array(Q_HOME) + [0.05, -0.05, 0.05])[:3, 3]
    cases = fuzz.cases(NAMES, Q_HOME, reach, seed=16)
    graph = Graph(['planner', 'sim_arm'], env=env,
                  params={'planner': {'execution': 'stream',
                                      'realtime_priority': realtime_priority},
                          'sim_arm': {'initial_positions': Q_HOME}})
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    client = None
    try:
        graph.start()
        client = Client(name='bench_inputs', raw=('joint_command', 'joint_states'), context=ctx)
        if not client.wait_ready(timeout=60.0):
            line('joint_command under inputs', f'graph not ready (dead: {graph.dead()})', '')
            return
        pubs = {'goal': client.goal_pub, 'waypoints': client.waypoints_pub,
                'ee_goal': client.ee_goal_pub, 'ee_path': client.ee_path_pub,
                'joint_states': client.node.create_publisher(JointState, 'joint_states',
                                                             qos_profile_sensor_data)}
        client.send_goal(NAMES, Q_HOME, timeout=10.0)
        client.wait_settled(Q_HOME, NAMES, 10.0, tol=2e-3, vel_tol=2e-2)

        n0, t0 = len(client.msgs['joint_command']), client.now()
        outcomes = fuzz.feed(client, pubs, cases)
        t1 = client.now()
        stamps, fuzz_gaps = _gaps(client, n0, t0, t1)
        late = Counter()
        sent = np.array([o.sent for o in outcomes])
        for k in np.flatnonzero(fuzz_gaps > TARGET):
            i = int(np.searchsorted(sent, stamps[k + 1])) - 1
            if i >= 0:
                o = outcomes[i].case
                late[f'{o.what} {o.label} ({len(o.data):,} B)'] += 1

        n0, q0 = len(client.msgs['joint_command']), client.now()
        client.spin(t1 - t0)
        _, quiet = _gaps(client, n0, q0, client.now())

        spec = (pathlib.Path(__file__).resolve().parents[1] / 'config' /
                'circle_time_optimal.yaml').read_text()
        srv = client.node.create_client(PlanTrajectory, 'planner/plan')
        client.wait(srv.service_is_ready, 10.0)
        n0, p0 = len(client.msgs['joint_command']), client.now()
        answered, took = 0, []
        for _ in range(plan_calls):
            start = time.monotonic()
            future = srv.call_async(PlanTrajectory.Request(spec=spec))
            client.wait(future.done, 30.0)
            took.append(time.monotonic() - start)
            answered += bool(future.done() and future.result().success)
        _, plan_gaps = _gaps(client, n0, p0, client.now())
    finally:
        if client is not None:
            client.close()
        rclpy.try_shutdown(context=ctx)
        graph.stop()
    refused = sum(1 for o in outcomes if o.answer and o.answer != 'planned')
    lost = sum(1 for o in outcomes if o.answer is None)
    line(f'joint_command gaps, {len(cases)} malformed inputs ({refused} refused, '
         f'{lost} lost)', _figures(fuzz_gaps), f'no input: {_figures(quiet)}', 'max < 20 ms')
    for label, count in late.most_common(5):
        print(f'    gap > 20 ms after: {label} x{count}')
    line(f'joint_command gaps, {plan_calls} planner/plan calls ({answered} planned, '
         f'{np.median(took):.2f} s each)', _figures(plan_gaps), f'no input: {_figures(quiet)}',
         'max < 20 ms')
