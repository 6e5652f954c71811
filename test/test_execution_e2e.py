"""planner -> FollowJointTrajectory -> sim_arm, as separate processes (the graph's default path).

The planner sends each plan as one goal and the controller interpolates it locally, so the arm
no longer depends on the planner while it moves: killed (SIGKILL) or stopped (SIGSTOP) in the
middle of a motion, the motion completes as planned. Every wait is for the event asserted on.
"""
import os
import signal
import subprocess
import sys

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
pytest.importorskip('control_msgs')

from control_msgs.msg import JointTrajectoryControllerState  # noqa: E402

from trajectory_planner.ros.graph import Client, Graph, private_env  # noqa: E402

NAMES = ['joint1', 'joint2', 'joint3']
A = [0.0, 0.0, 0.0]
B = [1.2, -0.9, 1.0]
STARTUP = 60.0


@pytest.fixture
def graph(tmp_path):
    # a start 0.3 s after planning: every plan reaches the controller before it starts, also on
    # a loaded machine, so that two runs of one motion track alike (a late plan is joined)
    g = Graph(['planner', 'sim_arm'], env=private_env(os.environ['ROS_DOMAIN_ID']),
              params={'planner': {'switch_lead': 0.3}},
              log_dir=tmp_path / 'logs')
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    client = None
    try:
        g.start()
        client = Client(name='exec_e2e_client', context=ctx, keep_commands=False)
        client.ctrl = []
        client.node.create_subscription(JointTrajectoryControllerState,
                                        'sim_arm/controller_state', client.ctrl.append, 100)
        assert client.wait_ready(timeout=STARTUP), g.log_tail('planner')
        client.graph = g
        yield client
    finally:
        if client is not None:
            client.close()
        rclpy.try_shutdown(context=ctx)
        g.stop(timeout=5.0)


def results(client, since=0):
    """(status, error_code) of the planner's 'execution' reports after diagnostics ``since``."""
    out = []
    for _, st in client.statuses(since, 'execution'):
        values = {kv.key: kv.value for kv in st.values}
        out.append((values.get('status'), values.get('error_code'), st.message))
    return out


def states_since(client, t):
    """(t, q, qd) arrays of the joint_states stamped at or after t (s)."""
    rows = []
    for m in client.msgs['joint_states']:
        ts = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        if ts >= t:
            rows.append((ts, m.position, m.velocity))
    return (np.array([r[0] for r in rows]), np.array([r[1] for r in rows]),
            np.array([r[2] for r in rows]))


def move(client, q, timeout=15.0):
    n_diag = len(client.msgs['diagnostics'])
    plan, reason, _ = client.send_goal(NAMES, q)
    assert plan is not None, reason
    duration = plan.points[-1].time_from_start.sec + plan.points[-1].time_from_start.nanosec * 1e-9
    return plan, duration, n_diag


def test_goal_executes_through_the_action_and_survives_a_killed_planner(graph):
    # `send` goes the same way and reports the controller's result
    n_diag = len(graph.msgs['diagnostics'])
    res = subprocess.run([sys.executable, '-m', 'trajectory_planner.cli', 'send', '--goal',
                          ','.join(map(str, B)), '--tolerance', '0.01'], env=graph.graph.env,
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr
    assert 'controller: plan 1: SUCCEEDED (0)' in res.stdout, res.stdout
    graph.wait(lambda: ('SUCCEEDED', '0') in [r[:2] for r in results(graph, n_diag)], 10.0)
    assert ('SUCCEEDED', '0') in [r[:2] for r in results(graph, n_diag)], results(graph)
    assert graph.wait_settled(B, NAMES, 5.0, tol=0.01)
    # the next plan starts from where the controller is; the planner dies 0.3 s into it
    t_sent = graph.now()
    plan, duration, _ = move(graph, A)
    t_start = plan.header.stamp.sec + plan.header.stamp.nanosec * 1e-9
    graph.wait(lambda: graph.now() > t_start + 0.3, 5.0)
    graph.graph.signal('planner', signal.SIGKILL)
    assert graph.wait_settled(A, NAMES, duration + 10.0, tol=0.01), graph.last_state()
    t, q, qd = states_since(graph, t_sent)
    assert t[-1] > t_start + duration - 0.2
    # the motion went on as planned after the kill: no stop in the middle
    during = (t > t_start + 0.35) & (t < t_start + duration - 0.35)
    assert np.all(np.max(np.abs(qd[during]), axis=1) > 0.05)


def tracking_error(client, t0, t1):
    """Largest |reference - position| the controller reported (controller_state) in [t0, t1]."""
    errs = [np.max(np.abs(m.error.positions)) for m in client.ctrl
            if t0 <= m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 <= t1]
    assert len(errs) > 10
    return max(errs)


def test_a_stalled_planner_does_not_change_the_tracking(graph):
    """SIGSTOP for 300 ms mid-motion: the controller's tracking error is what it is without the
    stall, within 1 mrad."""
    errs = []
    for stall in (False, True):
        for target in (B, A):
            plan, duration, _ = move(graph, target)
            t0 = plan.header.stamp.sec + plan.header.stamp.nanosec * 1e-9
            if stall and target is A:
                graph.wait(lambda t0=t0: graph.now() > t0 + 0.3, 5.0)
                graph.graph.signal('planner', signal.SIGSTOP)
                graph.spin(0.3)
                graph.graph.signal('planner', signal.SIGCONT)
            assert graph.wait_settled(target, NAMES, duration + 10.0, tol=0.01)
            graph.spin(0.5)           # the next motion starts from rest, as this one did
            if target is A:
                errs.append(tracking_error(graph, t0 + 0.15, t0 + duration))
    assert abs(errs[1] - errs[0]) < 1e-3, errs
