"""planner -> FollowJointTrajectory -> sim_arm, as separate processes (the graph's default path).

The planner sends each plan as one goal and the controller interpolates it locally, so the arm
no longer depends on the planner while it moves: killed (SIGKILL) or stopped (SIGSTOP) in the
middle of a motion, the motion completes as planned. Every wait is for the event asserted on.
"""
import signal
import subprocess
import sys

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
pytest.importorskip('control_msgs')

from control_msgs.msg import JointTrajectoryControllerState  # noqa: E402
from helpers import live_graph  # noqa: E402

NAMES = ['joint1', 'joint2', 'joint3']
A = [0.0, 0.0, 0.0]
B = [1.2, -0.9, 1.0]
STARTUP = 60.0


@pytest.fixture
def graph(tmp_path):
    # a start 0.3 s after planning: every plan reaches the controller before it starts, also on
    # a loaded machine, so that two runs of one motion track alike (a late plan is joined)
    with live_graph(['planner', 'sim_arm'], tmp_path / 'logs', 'exec_e2e_client',
                    params={'planner': {'switch_lead': 0.3}}, startup=STARTUP,
                    keep_commands=False) as client:
        client.ctrl = []
        client.node.create_subscription(JointTrajectoryControllerState,
                                        'sim_arm/controller_state', client.ctrl.append, 100)
        yield client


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


def test_a_goal_during_an_s_curve_keeps_q_qd_qdd_continuous_and_sim_arm_within_its_limits(
        graph):
    """The default goal law with lab_3dof's jerk limits is the S-curve: a second goal sent while
    the first accelerates starts from the first one's setpoint (q, qd and qdd), the reference
    the controller follows stays C2 (its jerk within the limit between every two
    controller_state samples) and sim_arm never has to limit the motion."""
    from trajectory_planner.kinematics import load_robot
    from trajectory_planner.online import plan_goal
    lim = load_robot('lab_3dof').limits
    vmax, amax, jmax = 0.9 * lim.velocity, 0.9 * lim.acceleration, lim.jerk   # params.yaml
    C = [-0.4, 0.5, -0.6]
    # the controller's state reaches this client (discovery can lag on a loaded machine)
    assert graph.wait(lambda: len(graph.ctrl) > 5, 30.0)
    n_diag, n_ctrl = len(graph.msgs['diagnostics']), len(graph.ctrl)
    plan_b, dur_b, _ = move(graph, B)
    plan_c, dur_c, _ = move(graph, C)            # at once: B is still accelerating then
    assert graph.wait_settled(C, NAMES, dur_c + 10.0, tol=0.01), (
        graph.last_state(), results(graph, n_diag), [
            (st.name, st.message) for arr in graph.msgs['diagnostics'][n_diag:]
            for st in arr.status if st.level])

    def stamp(msg):
        return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
    switch = stamp(plan_c) - stamp(plan_b)
    assert 0.0 < switch < dur_b
    # B as the planner planned it (S-curve from its first point at rest), evaluated at C's start
    p0 = plan_b.points[0]
    assert not any(p0.velocities) and not any(p0.accelerations)
    ref_b, _ = plan_goal('scurve', np.array(p0.positions), np.zeros(3), np.zeros(3),
                         np.array(B), vmax, amax, 0.0, jmax=jmax)
    assert ref_b.duration == pytest.approx(dur_b, abs=1e-6)
    q, qd, qdd = ref_b.state(switch)
    c0 = plan_c.points[0]
    np.testing.assert_allclose(c0.positions, q, atol=1e-6)
    np.testing.assert_allclose(c0.velocities, qd, atol=1e-6)
    np.testing.assert_allclose(c0.accelerations, qdd, atol=1e-5)
    assert np.abs(qdd).max() > 0.5                  # a replan while accelerating: C2 matters
    # the reference the arm followed: qd and qdd continuous across the switch
    ref = [(stamp(m), np.array(m.reference.velocities), np.array(m.reference.accelerations))
           for m in graph.ctrl[n_ctrl:]]
    t = np.array([r[0] for r in ref])
    v, a = np.array([r[1] for r in ref]), np.array([r[2] for r in ref])
    dt = np.diff(t)
    ok = dt > 0
    assert t[0] < stamp(plan_c) < t[-1] and ok.sum() > 20
    # (stamps as float seconds since the epoch resolve ~0.2 us, 1e-5 of an interval; a
    # trapezoid's step would be 3.6 rad/s^2 in 20 ms, 4.5 x the jerk limit)
    slack = 1 + 1e-4
    rj = (np.abs(np.diff(a, axis=0))[ok] / (jmax * dt[ok, None])).max(axis=1)
    k = int(np.argmax(rj))
    late = [st.message for arr in graph.msgs['diagnostics'][n_diag:] for st in arr.status
            if st.name == 'sim_arm: trajectory' and st.level]
    assert rj[k] <= slack, (f'mean jerk {rj[k]:.6f} x the limit {t[1:][ok][k] - stamp(plan_c):.3f} '
                            f's after the switch', a[1:][ok][k - 1:k + 1], late)
    assert np.all(np.abs(np.diff(v, axis=0))[ok] <= amax * dt[ok, None] * slack)
    # sim_arm did not limit anything; B was preempted, C reached
    limited = [st.message for arr in graph.msgs['diagnostics'][n_diag:] for st in arr.status
               if st.name == 'sim_arm: limits' and st.level]
    assert limited == []
    assert graph.wait(lambda: ('SUCCEEDED', '0') in [r[:2] for r in results(graph, n_diag)],
                      10.0), results(graph, n_diag)
