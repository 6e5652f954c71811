"""``trajectory-planner send``: a spec is executed as ``plan`` plans it, within the spec's limits.

ROS-free: the points send gives the planner (online.waypoints_reproducing) rebuild the spec's
plan, checked with scipy's Hermite interpolation (BPoly.from_derivatives: the cubic / quintic
pieces through given q, qd (, qdd) that the planner's waypoints path builds), and what send
cannot honour is refused with exit 2. Then a live graph (planner, sim_arm, recorder as
processes, the default execution through the controller): ``send config/limits_goal.yaml``
moves the arm at the spec's limits, not the planner's, and a ``send --no-wait`` goal is in the
bag. The graph's observer is a plain node with no goal/waypoints publisher, so that the recorder
subscribes to them only when send's publisher shows up.
"""

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import BPoly

from trajectory_planner.errors import PlanningError
from trajectory_planner.online import waypoints_reproducing
from trajectory_planner.spec import plan_spec

CONFIG = Path(__file__).resolve().parents[1] / 'config'
EXAMPLES = ['limits_goal.yaml', 'scurve_goal.yaml', 'task_b.yaml', 'via_spline_limits.yaml',
            'scurve_via.yaml', 'lspb_cruise.yaml', 'guarded_move.yaml']
TIMED = [{'time': 0.0, 'positions': [0, 0, 0]}, {'time': 1.0, 'positions': [0.5, 0.2, 0.1]},
         {'time': 2.5, 'positions': [1.0, -0.5, 0.3]}]


def _hermite(t, q, qd, qdd):
    """Per-joint BPoly through the points (degree 3 with q, qd; 5 with qdd too)."""
    polys = []
    for j in range(q.shape[1]):
        cols = [q[:, j], qd[:, j]] + ([] if qdd is None else [qdd[:, j]])
        polys.append(BPoly.from_derivatives(t, np.stack(cols, axis=1)))
    return polys


def _check_rebuilt(result, rate=100.0, max_points=1000):
    traj = result.trajectory
    t, q, qd, qdd = waypoints_reproducing(traj, rate, max_points, result.vmax, result.amax,
                                          result.jmax)
    assert t[0] == 0.0 and abs(t[-1] - traj.duration) < 1e-9 and len(t) <= max_points
    polys = _hermite(t, q, qd, qdd)
    s = np.linspace(0.0, traj.duration, 40_001)
    rebuilt = np.stack([p(s) for p in polys], axis=1)
    np.testing.assert_allclose(rebuilt, traj.position(traj.t0 + s), atol=2e-6)
    for order, lim in ((1, result.vmax), (2, result.amax)):
        if lim is not None:
            peak = np.abs(np.stack([p.derivative(order)(s) for p in polys], axis=1)).max(axis=0)
            assert np.all(peak <= np.asarray(lim) * (1 + 1e-4)), (order, peak, lim)
    return t, q, qd, qdd


@pytest.mark.parametrize('name', EXAMPLES)
def test_the_points_rebuild_each_example_spec_within_its_limits(name):
    _check_rebuilt(plan_spec(str(CONFIG / name)))


@pytest.mark.parametrize('profile', ['quintic', 'sinusoidal', 'polynomial', 'cubic', 'spline'])
def test_the_points_rebuild_timed_profiles(profile):
    waypoints = TIMED if profile != 'sinusoidal' else TIMED[::2]
    t, *_ = _check_rebuilt(plan_spec({'profile': profile, 'robot': 'lab_3dof',
                                      'waypoints': waypoints}))
    if profile in ('cubic', 'spline', 'quintic'):
        assert len(t) == len(waypoints)          # exact from the breakpoints alone


def test_the_trapezoid_goes_as_its_switches_and_keeps_the_spec_limits():
    # limits_goal.yaml: joint1 binds, pi/2 at 1 rad/s and 2 rad/s^2: T = pi/2 + 0.5 s
    result = plan_spec(str(CONFIG / 'limits_goal.yaml'))
    t, q, qd, qdd = _check_rebuilt(result)
    assert abs(t[-1] - (math.pi / 2 + 0.5)) < 1e-9
    assert qdd is None                          # the trapezoid's qdd steps: cubic Hermite
    assert abs(np.abs(qd[:, 0]).max() - 1.0) < 1e-9


def test_a_plan_that_ends_moving_or_needs_too_many_points_is_refused():
    moving = {'profile': 'cubic', 'waypoints': [
        {'time': 0.0, 'positions': [0, 0, 0]},
        {'time': 1.0, 'positions': [0.5, 0, 0], 'velocities': [0.3, 0, 0]}]}
    with pytest.raises(PlanningError, match=r'waypoints\[-1\]\.velocities: the plan ends moving '
                                            r'\(joint1 0\.3\)'):
        waypoints_reproducing(plan_spec(moving).trajectory, 100.0, 1000)
    result = plan_spec(str(CONFIG / 'limits_goal.yaml'))
    with pytest.raises(PlanningError, match=r'profile: the plan needs 8 points .* more than the '
                                            r'5 allowed'):
        waypoints_reproducing(result.trajectory, 100.0, 5, result.vmax, result.amax)


def _cli(args, env=None, timeout=120):
    return subprocess.run([sys.executable, '-m', 'trajectory_planner.cli', 'send'] + args,
                          env=env, capture_output=True, text=True, timeout=timeout)


def test_send_refuses_a_spec_it_cannot_honour_with_exit_2_and_one_line(tmp_path):
    spec = tmp_path / 'moving.yaml'
    spec.write_text('profile: cubic\nwaypoints:\n  - {time: 0, positions: [0, 0, 0]}\n'
                    '  - {time: 1, positions: [0.5, 0, 0], velocities: [0.3, 0, 0]}\n')
    res = _cli([str(spec)])
    assert res.returncode == 2, res.stderr
    assert res.stderr.count('\n') == 1 and 'waypoints[-1].velocities' in res.stderr
    res = _cli([str(CONFIG / 'limits_goal.yaml'), '--max-points', '5'])
    assert res.returncode == 2 and res.stderr.startswith('trajectory-planner send: error: profile:')
    res = _cli([str(CONFIG / 'limits_goal.yaml'), '--rate', 'nan'])
    assert res.returncode == 2 and '--rate' in res.stderr


# -- a live graph --------------------------------------------------------------------------------
class Observer:
    """A plain node that keeps joint_states and the latched planned_trajectory (and publishes
    nothing on goal/waypoints)."""

    def __init__(self, context):
        import rclpy
        from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data
        from sensor_msgs.msg import JointState
        from std_srvs.srv import Trigger
        from trajectory_msgs.msg import JointTrajectory
        self.node = rclpy.create_node('send_observer', context=context)
        self.states, self.plans = [], []
        self.node.create_subscription(JointState, 'joint_states', self.states.append,
                                      qos_profile_sensor_data)
        self.node.create_subscription(
            JointTrajectory, 'planned_trajectory', self.plans.append,
            QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.stop = self.node.create_client(Trigger, 'recorder/stop')
        self.executor = rclpy.executors.SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)

    def wait(self, condition, timeout):
        from trajectory_planner.ros.graph import wait_for
        return wait_for(condition, timeout, lambda dt: self.executor.spin_once(timeout_sec=dt))

    def close(self):
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()


@pytest.fixture(scope='module')
def graph(tmp_path_factory):
    rclpy = pytest.importorskip('rclpy')
    from trajectory_planner.ros.graph import Graph, private_env
    run = tmp_path_factory.mktemp('send_graph')
    env = private_env(os.environ['ROS_DOMAIN_ID'])
    g = Graph(['planner', 'sim_arm', 'recorder'], env=env, log_dir=run / 'logs',
              params={'recorder': {'output': str(run / 'bag')}})
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    obs = None
    try:
        g.start()
        obs = Observer(ctx)
        # the recorder is up (send waits for a recorder only once it sees one)
        if not obs.wait(lambda: obs.states and 'recorder' in obs.node.get_node_names(), 120.0):
            pytest.fail(f'no joint_states or no recorder in 120 s; dead: {g.dead()}')
        obs.graph, obs.bag = g, run / 'bag'
        yield obs
    finally:
        if obs is not None:
            obs.close()
        rclpy.try_shutdown(context=ctx)
        g.stop(timeout=5.0)


def _send_spinning(graph, args, timeout=180.0):
    """Run ``send ARGS`` against the graph while the observer keeps receiving."""
    proc = subprocess.Popen([sys.executable, '-m', 'trajectory_planner.cli', 'send'] + args,
                            env=graph.graph.env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        graph.wait(lambda: proc.poll() is not None, timeout)
        out, err = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def _sec(stamp):
    return stamp.sec + stamp.nanosec * 1e-9


def test_send_executes_the_spec_at_its_limits_not_the_planners(graph):
    # the arm starts at rest at 0 (sim_arm's initial position), where the spec starts
    res = _send_spinning(graph, [str(CONFIG / 'limits_goal.yaml'), '--timeout', '60',
                                 '--wait-for', 'recorder'])
    out = res.stdout
    # a sim_arm stalled by the machine's load (a gap in joint_states, which send reports) can
    # miss the goal tolerance; the motion's limits are checked below either way
    if 'WARNING: gap of' not in out:
        assert res.returncode == 0, res.stdout + res.stderr
        assert 'controller: ' in out and 'SUCCEEDED' in out, out
    assert 'waiting for the planner' in out and 'found planner after' in out, out
    assert 'found /recorder subscribed to waypoints after' in out, out
    assert 'moving: ' in out and 'peaks (commanded | actual, limit' in out, out
    assert graph.wait(lambda: graph.plans, 10.0)
    plan = graph.plans[-1]
    start = _sec(plan.header.stamp)
    duration = _sec(plan.points[-1].time_from_start)
    assert abs(duration - (math.pi / 2 + 0.5)) < 1e-6       # the trapezoid at 1 rad/s, 2 rad/s^2
    assert graph.wait(lambda: _sec(graph.states[-1].header.stamp) > start + duration + 0.2, 20.0)
    during = [m for m in graph.states if start <= _sec(m.header.stamp) <= start + duration + 0.2]
    assert len(during) > 50, (len(graph.states), out)
    idx = [list(during[0].name).index(n) for n in ('joint1', 'joint2', 'joint3')]
    qd = np.abs(np.array([[m.velocity[i] for i in idx] for m in during])).max(axis=0)
    # the spec's velocity limits [1.0, 0.8, 1.5] (the planner's would be 0.9 x 2 = 1.8 rad/s);
    # joint1 binds and reaches its limit; the arm's feedback adds a little
    assert qd[0] <= 1.0 * 1.02 and qd[0] >= 0.98, qd
    assert qd[1] <= 0.8 * 1.02 and qd[2] <= 1.5 * 1.02, qd
    assert 'joint1: |qd| 1.000 | ' in out and ' of 1 rad/s' in out, out
    np.testing.assert_allclose([during[-1].position[i] for i in idx],
                               [-math.pi / 2, math.pi / 4, 0.5], atol=2e-3)


def test_send_no_wait_goal_reaches_the_recorder(graph):
    from std_srvs.srv import Trigger

    from trajectory_planner.bag import bag_info
    # --wait-for recorder: found however long discovery takes on a loaded machine (without it a
    # recorder discovered a second after the planner was ready is missed, and send says so)
    res = _send_spinning(graph, ['--goal=-1.2,0.6,0.4', '--no-wait', '--timeout', '60',
                                 '--wait-for', 'recorder'])
    assert res.returncode == 0, res.stdout + res.stderr
    assert 'found /recorder subscribed to goal after' in res.stdout, res.stdout
    assert graph.wait(graph.stop.service_is_ready, 20.0)
    future = graph.stop.call_async(Trigger.Request())
    assert graph.wait(future.done, 20.0) and future.result().success
    info = bag_info(str(graph.bag))
    counts = {t['name'].lstrip('/'): t['count'] for t in info['topics']}
    assert counts.get('goal') == 1, counts            # the only goal ever published
    assert counts.get('waypoints') == 1, counts       # limits_goal.yaml's, the test before
    assert (info.get('recorder') or {}).get('lost') == 0, info.get('recorder')


def test_send_a_spec_from_elsewhere_is_refused_or_approached(graph):
    # the arm is away from limits_goal.yaml's start (0, 0, 0) after the tests above
    assert graph.wait(lambda: graph.states, 10.0)
    idx = [list(graph.states[-1].name).index(n) for n in ('joint1', 'joint2', 'joint3')]
    assert max(abs(graph.states[-1].position[i]) for i in idx) > 0.1
    res = _send_spinning(graph, [str(CONFIG / 'limits_goal.yaml'), '--timeout', '60'])
    assert res.returncode == 1
    assert 'the spec starts at 0,0,0 and the arm is not there' in res.stderr, res.stderr
    res = _send_spinning(graph, [str(CONFIG / 'limits_goal.yaml'), '--timeout', '60',
                                 '--approach'])
    if 'WARNING: gap of' not in res.stdout:
        assert res.returncode == 0, res.stdout + res.stderr
    assert "approach: a goal to the spec's start 0,0,0" in res.stdout, res.stdout
    assert 'planned: 2.071 s' in res.stdout, res.stdout


def test_send_wait_for_a_node_that_never_comes_is_exit_1(graph):
    res = _send_spinning(graph, ['--goal=0,0,0', '--timeout', '4', '--wait-for', 'nosuchnode'])
    assert res.returncode == 1
    assert 'nosuchnode (--wait-for) not found or not subscribed to goal within 4 s' in \
        res.stderr, res.stderr


def test_send_a_closed_path_waits_for_its_end(graph, tmp_path):
    # it ends where it starts: the arm is "at the goal" before it moves
    spec = tmp_path / 'closed.yaml'
    spec.write_text('profile: cubic\nrobot: lab_3dof\nwaypoints:\n'
                    '  - {time: 0, positions: [-pi/2, pi/4, 0.5]}\n'
                    '  - {time: 1.5, positions: [-1.0, 0.5, 0.5]}\n'
                    '  - {time: 3, positions: [-pi/2, pi/4, 0.5]}\n')
    res = _send_spinning(graph, [str(spec), '--timeout', '60', '--approach'])
    if 'WARNING: gap of' not in res.stdout:
        assert res.returncode == 0, res.stdout + res.stderr
    assert 'planned: 3.000 s' in res.stdout and 'from 3 points sent' in res.stdout, res.stdout
    settled = float(res.stdout.split('settled after ')[1].split(' s')[0])
    assert settled >= 2.9, res.stdout
    # joint1 went 0.571 rad out and back: the peaks are the cubic's, not zero
    line = next(x for x in res.stdout.splitlines() if x.strip().startswith('joint1: |qd|'))
    assert float(line.split('|')[3].split()[0]) > 0.3, line
