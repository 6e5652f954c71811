"""Faults on a live graph that fit the test budget: spoofed joint_states and a sim_arm reset
mid-plan, through both execution paths (the planner's setpoint stream and sim_arm's
follow_joint_trajectory). The longer fault suite is ``make faults`` (faults/run.py).

lab_3dof: |q| <= pi, |qd| <= 2 rad/s, |qdd| <= 4 rad/s^2; sim_arm resets to q = 0.
"""

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from helpers import live_graph  # noqa: E402

from trajectory_planner.ros.convert import to_time_msg  # noqa: E402

NAMES = ['joint1', 'joint2', 'joint3']
WAIT = 20.0
STARTUP = 120.0
FAR = [-2.5, 2.0, -2.0]


def _sec(d):
    return d.sec + d.nanosec * 1e-9


@pytest.fixture(scope='module', params=['stream', 'action'])
def graph(request, tmp_path_factory):
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState
    with live_graph(['planner', 'sim_arm'], tmp_path_factory.mktemp(f'faults_{request.param}'),
                    f'faults_{request.param}', startup=STARTUP,
                    params={'planner': {'execution': request.param}}) as client:
        client.spoof = client.node.create_publisher(JointState, 'joint_states',
                                                    qos_profile_sensor_data)
        yield client


def _go(client, q):
    n_diag = len(client.msgs['diagnostics'])
    plan, why, _ = client.send_goal(NAMES, q, timeout=WAIT)
    assert plan is not None, why
    assert client.wait_settled(q, NAMES, _sec(plan.points[-1].time_from_start) + WAIT,
                               tol=1e-3, vel_tol=1e-2), (
        client.last_state(), [st.message for _, st in client.statuses(n_diag)],
        client.graph.log_tail('sim_arm', 10))
    return plan


def _planner_says(client, since, what, text):
    """The first planner status on ``what`` from message ``since`` on that contains ``text``."""
    def found():
        return next((st for _, st in client.statuses(since, what) if text in st.message), None)
    return client.wait(found, WAIT)


def _spoof(client, q, qd=None):
    """Publish one spoofed joint_states sample, stamped after the newest real one (so that its
    refusal is for its values, not for going back in time)."""
    msg = client.JointState(name=NAMES, position=[float(x) for x in q],
                            velocity=[float(x) for x in (qd if qd is not None else [0.0] * 3)])
    last = client.stamp('joint_states', -1) if client.msgs['joint_states'] else 0.0
    msg.header.stamp = to_time_msg(max(client.now(), last + 1e-3))
    client.spoof.publish(msg)


def _spoof_until_refused(client, since, q, qd, reason):
    """Publish the spoofed sample every 0.2 s until the planner's rejection containing
    ``reason`` comes (at most WAIT s): joint_states is best effort and the planner keeps the
    last 5 samples, so one sample among sim_arm's 100 Hz can be lost or overwritten. Between two
    copies the real samples clear the planner's memory of the jump."""
    deadline = client.now() + WAIT
    while client.now() < deadline:
        _spoof(client, q, qd)
        st = client.wait(lambda: next((st for _, st in client.statuses(since, 'joint_states')
                                       if reason in st.message), None), 0.2)
        if st is not None:
            return st
    return None


@pytest.mark.parametrize('offset, qd, reason', [
    ([1.0, 0.0, 0.0], None, 'joint1 jumped'),
    ([10.0, 0.0, 0.0], None, 'outside its position limits'),
    ([0.0, 0.0, 0.0], [0.0, 1e300, 0.0], 'exceeds its velocity limit'),
])
def test_a_spoofed_joint_states_sample_is_refused_and_not_planned_from(graph, offset, qd,
                                                                       reason):
    home = np.array([0.3, -0.2, 0.4])
    _go(graph, home)
    n_diag = len(graph.msgs['diagnostics'])
    st = _spoof_until_refused(graph, n_diag, home + offset, qd, reason)
    assert st is not None and st.message.startswith('rejected'), \
        [s.message for _, s in graph.statuses(n_diag)]
    # the next goal starts where the arm is, not where the spoofed sample put it
    n_diag = len(graph.msgs['diagnostics'])
    plan = _go(graph, [0.5, 0.0, 0.2])
    assert np.abs(np.array(plan.points[0].positions) - home).max() < 2e-3, (
        plan.points[0], [st.message for _, st in graph.statuses(n_diag)])


def test_a_reset_mid_plan_holds_the_measured_state_and_warns(graph):
    _go(graph, [0.0, 0.0, 0.0])
    plan, why, _ = graph.send_goal(NAMES, FAR, timeout=WAIT)
    assert plan is not None, why
    t0 = _sec(plan.header.stamp)
    # mid-motion: the arm is well away from q = 0, where the reset puts it
    assert graph.wait(lambda: graph.now() > t0 + 0.8, WAIT)
    n_diag = len(graph.msgs['diagnostics'])
    res = graph.call_trigger('sim_arm/reset', timeout=WAIT)
    assert res is not None and res.success, res
    t_reset = graph.now()
    st = _planner_says(graph, n_diag, 'joint_states', 'restarted or reset')
    assert st is not None and st.level == st.WARN, [s.message for _, s in graph.statuses(n_diag)]
    # one second of arm time after the reset: it stays at q = 0, nothing drives it on towards
    # the old plan (before, the planner's old setpoints took it there at full speed)
    n_js = len(graph.msgs['joint_states'])
    assert graph.wait(lambda: graph.msgs['joint_states'] and
                      graph.stamp('joint_states', -1) > t_reset + 1.0, WAIT)
    after = [m for m in graph.msgs['joint_states'][n_js:]
             if _sec(m.header.stamp) > t_reset + 0.05]
    q = np.array([m.position for m in after])
    assert np.abs(q).max() < 0.02, np.abs(q).max()
    # and the next goal is planned from there
    plan = _go(graph, [0.4, 0.3, -0.3])
    np.testing.assert_allclose(plan.points[0].positions, 0.0, atol=0.02)
