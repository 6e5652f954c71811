"""A live graph (planner streaming joint_command, sim_arm) fed the seeded malformed messages of
:mod:`trajectory_planner.ros.fuzz` on every input topic: each must be refused with a bounded
diagnostic (or, for the few valid ones, planned), no node may exit or log a Traceback, the
planner's memory must stay bounded, and the joint_command stream must keep going.

The stream's gap is measured from the planner's own stamps (the time each setpoint was evaluated
at): a bound on the planner, not on this test's speed. On the shared 2-core CI machine the
scheduler alone can hold a process for tens of ms, so the test asserts GAP_BOUND (well below the
0.7-1.35 s that deserializing a 100k-point message in the executor took) and prints the figure;
the 20 ms target is measured in ``benchmarks/graph.py`` (section 7) next to the same stream with
no inputs arriving.
"""


import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from helpers import live_graph  # noqa: E402

from trajectory_planner.kinematics import load_robot  # noqa: E402
from trajectory_planner.ros import fuzz  # noqa: E402
from trajectory_planner.ros.diagnostics import MAX_MESSAGE  # noqa: E402

STARTUP = 120.0
WAIT = 10.0
GAP_BOUND = 0.3          # s between consecutive joint_command stamps (see the docstring)
RSS_GROWTH = 150e6       # bytes: the planner's peak RSS over its RSS before the fuzz
Q_HOME = [0.2, 0.6, -0.4]


def _rss(pid):
    """(VmRSS, VmHWM) of a process, bytes."""
    out = {}
    with open(f'/proc/{pid}/status') as fh:
        for line in fh:
            key, _, rest = line.partition(':')
            if key in ('VmRSS', 'VmHWM'):
                out[key] = int(rest.split()[0]) * 1024
    return out['VmRSS'], out['VmHWM']


@pytest.fixture(scope='module')
def graph(tmp_path_factory):
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState
    logs = tmp_path_factory.mktemp('fuzz_messages')
    with live_graph(['planner', 'sim_arm'], logs, 'fuzz_messages', startup=STARTUP,
                    params={'planner': {'execution': 'stream'},
                            'sim_arm': {'initial_positions': Q_HOME}},
                    raw=('joint_command', 'joint_states')) as client:
        client.pubs = {'goal': client.goal_pub, 'waypoints': client.waypoints_pub,
                       'ee_goal': client.ee_goal_pub, 'ee_path': client.ee_path_pub,
                       'joint_states': client.node.create_publisher(
                           JointState, 'joint_states', qos_profile_sensor_data)}
        client.logs = logs
        yield client


def test_malformed_messages_on_every_input_are_refused_and_the_stream_goes_on(graph):
    robot = load_robot('lab_3dof')
    names = list(robot.joint_names)
    reach = robot.fk(np.array(Q_HOME) + [0.05, -0.05, 0.05])[:3, 3]
    cases = fuzz.cases(names, Q_HOME, reach, max_points=1000, seed=16)
    assert {c.what for c in cases} == set(fuzz.ROLES)
    plan, why, _ = graph.send_goal(names, Q_HOME, timeout=WAIT)     # the stream is running
    assert plan is not None, why
    assert graph.wait_settled(Q_HOME, names, WAIT + 2.0, tol=2e-3, vel_tol=2e-2)
    pid = graph.graph.procs['planner'].pid
    rss0, _ = _rss(pid)
    n_cmd0 = len(graph.msgs['joint_command'])
    t_start = graph.now()
    outcomes = fuzz.feed(graph, graph.pubs, cases, timeout=WAIT)
    # a large joint_states may be lost by best-effort DDS; every other case must be answered
    lossy = [o for o in outcomes if o.case.what in fuzz.LOSSY
             and len(o.case.data) > fuzz.LOSSY_BYTES]
    lost = [o.case.label for o in lossy if o.answer is None]
    results = [(o.case, o.answer) for o in outcomes if o.answer is not None or o not in lossy]
    for case, got in results:
        assert got, f'{case.what} {case.label}: no rejection (nor plan) within {WAIT:g} s'
    t_end = graph.now()
    graph.spin(0.3)
    # every refusal is one bounded line (on the status 'planner: <topic>')
    for case, got in results:
        if got != 'planned':
            assert len(got) <= MAX_MESSAGE + 40 and '\n' not in got, (case.label, got)
    too_big = [got for case, got in results if len(case.data) > 1_000_000]
    assert too_big and all('not read' in got for got in too_big), too_big
    # no node exited or logged a traceback
    assert graph.graph.dead() == {}
    for name in ('planner', 'sim_arm'):
        text = (graph.logs / f'{name}.log').read_text(errors='replace')
        assert 'Traceback' not in text, graph.graph.log_tail(name, 40)
    # bounded memory: 53 MB of messages went in, the largest 6 MB
    rss1, hwm = _rss(pid)
    assert hwm - rss0 < RSS_GROWTH, (rss0, rss1, hwm)
    # the joint_command stream did not stop: stamps over the whole fuzz, none far apart
    stamps = np.array([graph.stamp('joint_command', k)
                       for k in range(n_cmd0, len(graph.msgs['joint_command']))])
    inside = stamps[(stamps >= t_start) & (stamps <= t_end)]
    assert inside.size and inside[0] - t_start < GAP_BOUND and t_end - inside[-1] < GAP_BOUND
    gaps = np.diff(inside)
    print(f'\n{len(cases)} messages ({sum(len(c.data) for c in cases) / 1e6:.1f} MB) in '
          f'{t_end - t_start:.1f} s: joint_command gap max {1e3 * gaps.max():.1f} ms, p99 '
          f'{1e3 * np.percentile(gaps, 99):.1f} ms ({gaps.size} gaps, {(gaps > 0.02).sum()} '
          f'over 20 ms); planner RSS {rss0 / 1e6:.0f} -> {rss1 / 1e6:.0f} MB, peak '
          f'{hwm / 1e6:.0f} MB; large joint_states lost by DDS: {len(lost)}')
    assert gaps.max() < GAP_BOUND
    # still answering: a goal is planned and executed
    plan, why, _ = graph.send_goal(names, Q_HOME, timeout=WAIT)
    assert plan is not None, why


def test_malformed_controller_states_are_refused_by_a_planner_with_a_controller(tmp_path):
    """controller_state, which only a planner executing through a controller subscribes: a
    planner alone (execution: action) gets every case on sim_arm/controller_state."""
    from control_msgs.msg import JointTrajectoryControllerState
    from rclpy.qos import qos_profile_sensor_data
    names = list(load_robot('lab_3dof').joint_names)
    cases = fuzz.cases(names, Q_HOME, [0.5, 0.0, 0.3], seed=17, roles=fuzz.CONTROLLER_ROLES)
    assert len(cases) >= 15
    pubs = []

    def ready(client, startup):
        # matched is not enough on a best-effort topic: a message published as the planner's
        # reader matches can be lost (seen: the first case, never answered). Ready is a probe
        # answered: a state of one unknown joint, sent until its rejection comes back
        pub = client.node.create_publisher(JointTrajectoryControllerState,
                                           'sim_arm/controller_state', qos_profile_sensor_data)
        pubs.append(pub)
        deadline = client.now() + startup
        if not client.wait(lambda: pub.get_subscription_count() >= 1, startup):
            return False
        while client.now() < deadline:
            n_diag = len(client.msgs['diagnostics'])
            pub.publish(JointTrajectoryControllerState(joint_names=['probe']))
            if client.wait(lambda a=n_diag: any(
                    "'probe'" in st.message
                    for _, st in client.statuses(a, 'controller_state')), 1.0):
                client.spin(0.6)        # past the planner's 0.5 s de-duplication of reports
                return True
        return False

    with live_graph(['planner'], tmp_path, 'fuzz_controller_state', startup=STARTUP,
                    ready=ready, params={'planner': {'execution': 'action'}}) as client:
        outcomes = fuzz.feed(client, {'controller_state': pubs[0]}, cases, timeout=WAIT)
        for o in outcomes:
            if o.answer is None:          # best effort: only a large message may be lost
                assert len(o.case.data) > fuzz.LOSSY_BYTES, o.case.label
                continue
            assert o.answer.startswith('rejected: ') and len(o.answer) <= MAX_MESSAGE + 40
            assert '\n' not in o.answer, o.answer
        assert sum(o.answer is not None for o in outcomes) >= len(cases) - 3
        assert client.graph.dead() == {}
        assert 'Traceback' not in (tmp_path / 'planner.log').read_text(errors='replace')
