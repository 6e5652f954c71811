"""The services across processes: kinematics/compute_fk and kinematics/compute_ik of a kinematics
node for each builtin robot, planner/plan of a planner node, each node its own process.

FK equals the Python API to 1e-12; IK round-trips 100 random reachable poses per robot (success
checked by FK of the returned q, in this process) and reports failure honestly; plan returns the
samples `trajectory-planner plan` prints for every example spec in config/. Bad requests get
success=false with the CLI's / Python API's message, and the nodes keep serving.
"""
import json
import math
import os
import random
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

rclpy = pytest.importorskip('rclpy')
pytest.importorskip('trajectory_planner_interfaces')

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from helpers import wait_until  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from trajectory_msgs.msg import JointTrajectoryPoint  # noqa: E402
from trajectory_planner_interfaces.srv import (  # noqa: E402
    ComputeFK,
    ComputeIK,
    PlanTrajectory,
)

from trajectory_planner.kinematics import load_robot  # noqa: E402
from trajectory_planner.kinematics.rotations import (  # noqa: E402
    matrix_from_quaternion,
    quaternion_from_matrix,
    rotation_vector,
)
from trajectory_planner.limits import number  # noqa: E402
from trajectory_planner.ros.convert import sec_to_duration  # noqa: E402
from trajectory_planner.ros.graph import node_command, private_env  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = ('lab_3dof', 'puma560', 'ur5e')
SPECS = sorted(p.name for p in (ROOT / 'config').glob('*.yaml') if p.name != 'params.yaml')
STARTUP = 120.0      # s: four processes importing numpy/scipy/rclpy on a loaded machine
CALL = 60.0          # s: one service call, bounded (an IK request on a loaded machine)


def random_q(robot, rng, n=1):
    """Configurations uniformly within the position limits (+-pi where a joint has none)."""
    lim = np.array(robot.limits.position, dtype=float)
    lo = np.where(np.isfinite(lim[:, 0]), lim[:, 0], -math.pi)
    hi = np.where(np.isfinite(lim[:, 1]), lim[:, 1], math.pi)
    return rng.uniform(lo, hi, (n, robot.n))


class Services:
    """A kinematics process per robot (namespace /<robot>), a planner process, one client."""

    def __init__(self, log_dir):
        self.env = private_env(os.environ['ROS_DOMAIN_ID'])
        self.procs, self.logs = {}, {}
        for name, node, params, ns in [('planner', 'planner', {'execution': 'topic'}, None)] + \
                [(r, 'kinematics', {'robot': r}, f'/{r}') for r in ROBOTS]:
            log = open(log_dir / f'{name}.log', 'wb')    # noqa: SIM115 - closed in close()
            self.logs[name] = log
            argv = node_command(node, params=params, remap={'__ns': ns} if ns else None)
            self.procs[name] = subprocess.Popen(argv, env=self.env, stdout=log,
                                                stderr=subprocess.STDOUT,
                                                stdin=subprocess.DEVNULL)
        self.log_dir = log_dir
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node('services_test_client', context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.diag = []
        self.node.create_subscription(DiagnosticArray, '/diagnostics',
                                      lambda m: self.diag.extend(m.status), 100)
        self.clients = {'plan': self.node.create_client(PlanTrajectory, '/planner/plan')}
        for r in ROBOTS:
            self.clients[f'{r}/fk'] = self.node.create_client(ComputeFK,
                                                              f'/{r}/kinematics/compute_fk')
            self.clients[f'{r}/ik'] = self.node.create_client(ComputeIK,
                                                              f'/{r}/kinematics/compute_ik')
        try:
            for cli in self.clients.values():
                wait_until(cli.service_is_ready, STARTUP, self.executor,
                           f'service {cli.srv_name} ({self.dead() or "all alive"})')
        except BaseException:
            self.close()         # the fixture never gets this object to close
            raise

    def dead(self):
        return {n: p.returncode for n, p in self.procs.items() if p.poll() is not None}

    def call(self, key, request):
        future = self.clients[key].call_async(request)
        wait_until(future.done, CALL, self.executor, f'the answer of {key}')
        return future.result()

    def log(self, name):
        return (self.log_dir / f'{name}.log').read_text(errors='replace')

    def close(self):
        try:
            self.executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
        finally:
            rclpy.try_shutdown(context=self.ctx)
            for p in self.procs.values():
                if p.poll() is None:
                    p.send_signal(2)
            for p in self.procs.values():
                try:
                    p.wait(10)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait(10)
            for f in self.logs.values():
                f.close()


@pytest.fixture(scope='module')
def srv(tmp_path_factory):
    s = None
    try:
        s = Services(tmp_path_factory.mktemp('services_logs'))
        yield s
        assert not s.dead(), s.dead()
    finally:
        if s is not None:
            s.close()


def fk_request(names, q, all_links=False):
    return ComputeFK.Request(joint_names=list(names), positions=[float(v) for v in q],
                             all_links=all_links)


def pose_matrix(pose):
    p, o = pose.position, pose.orientation
    T = np.eye(4)
    T[:3, :3] = matrix_from_quaternion([o.x, o.y, o.z, o.w])
    T[:3, 3] = [p.x, p.y, p.z]
    return T


# -- compute_fk ---------------------------------------------------------------------------------

@pytest.mark.parametrize('name', ROBOTS)
def test_compute_fk_equals_the_python_api(srv, name):
    robot = load_robot(name)
    rng = np.random.default_rng(11)
    order = list(range(robot.n))
    for k, q in enumerate(random_q(robot, rng, 25)):
        random.Random(k).shuffle(order)
        if k % 2:                       # names in a shuffled order
            req = fk_request([robot.joint_names[i] for i in order], q[order], all_links=k < 6)
        else:                           # no names: the robot's order
            req = fk_request([], q, all_links=k < 6)
        res = srv.call(f'{name}/fk', req)
        assert res.success, res.message
        T, J = robot.fk_jacobian(q)
        assert res.pose.header.frame_id == 'base_link'
        assert np.abs(pose_matrix(res.pose.pose) - T).max() <= 1e-12
        o = res.pose.pose.orientation
        q_ref = quaternion_from_matrix(T)
        assert np.abs(np.array([o.x, o.y, o.z, o.w]) - q_ref).max() <= 1e-12
        assert list(res.joint_names) == robot.joint_names
        assert np.abs(np.array(res.jacobian).reshape(6, robot.n) - J).max() <= 1e-12
        s = robot.singularity(q)
        assert res.manipulability == pytest.approx(s.manipulability, rel=1e-12, abs=1e-15)
        assert res.condition_number == pytest.approx(s.condition, rel=1e-9)
        assert res.singular == s.singular
        if req.all_links:
            frames = robot.fk_frames(q)
            assert list(res.link_names) == robot.link_names and len(res.link_poses) == \
                len(frames)
            for pose, F in zip(res.link_poses, frames):
                assert np.abs(pose_matrix(pose.pose) - F).max() <= 1e-12
        else:
            assert not res.link_names and not res.link_poses


def test_compute_fk_at_a_singularity(srv):
    # the lab arm is singular at q2 = 0 (det J = -L1 L2 sin q2)
    res = srv.call('lab_3dof/fk', fk_request([], [0.3, 0.0, -1.0]))
    assert res.success and res.singular and res.manipulability < 1e-12
    assert res.condition_number > 1e6


@pytest.mark.parametrize('names, q, says', [
    ([], [0.1, 0.2], 'lab_3dof: expected 3 joint values (joint1, joint2, joint3), got 2'),
    ([], [0.1, float('nan'), 0.0], 'lab_3dof: q is not finite at joint(s) joint2'),
    (['joint1', 'joint2', 'elbow'], [0.0, 0.0, 0.0], "unknown joint name(s) ['elbow']"),
    (['joint1', 'joint1', 'joint2'], [0.0, 0.0, 0.0], "duplicate joint name 'joint1'"),
    (['joint1', 'joint2'], [0.0, 0.0], 'missing joint(s)'),
    (['joint3', 'joint2', 'joint1'], [0.0, 0.0], 'positions: expected 3 values (one per joint '
                                                  'name), got 2'),
    (['joint3', 'joint2', 'joint1'], [0.0, float('inf'), 0.0], 'positions: joint2 is not '
                                                                'finite (inf)'),
    ([], [0.0, 0.0, 1e9], 'joint3'),                         # outside its position limits
    ([], [0.0] * 100_000, 'expected 3 joint values'),        # huge
])
def test_compute_fk_refuses_bad_requests(srv, names, q, says):
    n_diag = len(srv.diag)
    res = srv.call('lab_3dof/fk', fk_request(names, q))
    assert not res.success and says in res.message, res.message
    assert not res.jacobian and res.pose.header.frame_id == ''
    def reported():
        return any(s.name == 'kinematics: compute_fk' and s.level == DiagnosticStatus.ERROR
                   and says in s.message for s in srv.diag[n_diag:])
    wait_until(reported, 10.0, srv.executor, 'the refusal on /diagnostics')
    assert srv.call('lab_3dof/fk', fk_request([], [0.0, 1.0, 0.0])).success


# -- compute_ik ---------------------------------------------------------------------------------

def ik_request(T, mode, seed=(), seed_names=(), **kw):
    req = ComputeIK.Request(mode=mode, seed=[float(v) for v in seed],
                            seed_names=list(seed_names), **kw)
    p, o = req.target.pose.position, req.target.pose.orientation
    p.x, p.y, p.z = (float(v) for v in T[:3, 3])
    o.x, o.y, o.z, o.w = (float(v) for v in quaternion_from_matrix(T))
    return req


@pytest.mark.parametrize('name', ROBOTS)
def test_compute_ik_round_trips_100_reachable_poses(srv, name):
    robot = load_robot(name)
    lim = np.array(robot.limits.position, dtype=float)
    mode = ComputeIK.Request.PLANAR if robot.planar else ComputeIK.Request.POSE
    rng = np.random.default_rng(7)
    for k, q_true in enumerate(random_q(robot, rng, 100)):
        T = robot.fk(q_true)
        res = srv.call(f'{name}/ik', ik_request(T, mode))
        assert res.success, (k, res.message)
        assert list(res.joint_names) == robot.joint_names
        q = np.array(res.positions)
        assert np.all(q >= lim[:, 0]) and np.all(q <= lim[:, 1])
        F = robot.fk(q)                  # verified here, by FK of the answer
        pos_err = np.linalg.norm(F[:3, 3] - T[:3, 3])
        if robot.planar:
            phi = math.remainder(math.atan2(F[1, 0], F[0, 0]) - math.atan2(T[1, 0], T[0, 0]),
                                 2 * math.pi)
            err = math.hypot(pos_err, phi)
        else:
            rot_err = np.linalg.norm(rotation_vector(T[:3, :3] @ F[:3, :3].T))
            err = math.hypot(pos_err, rot_err)
        assert err <= 1e-6 and res.residual <= 1e-6
        assert res.residual == pytest.approx(err, rel=1e-6, abs=1e-12)
        assert res.iterations >= 0 and res.seeds_tried >= 1


def test_compute_ik_is_the_python_apis_and_seeds_from_joint_states(srv):
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import JointState

    robot = load_robot('puma560')
    T = robot.fk([0.3, -0.5, 0.4, 0.1, 0.6, -0.2])
    # no joint_states yet: Robot.ik's own start (the middle of the limits), the same answer
    # (to rounding: the linear algebra of another process may differ in the last bit)
    res = srv.call('puma560/ik', ik_request(T, ComputeIK.Request.POSE))
    ref = robot.ik(T)
    assert res.success and np.abs(np.array(res.positions) - ref.q).max() <= 1e-12
    assert (res.iterations, res.seeds_tried) == (ref.iterations, ref.seeds)
    state = [0.35, -0.45, 0.35, 0.15, 0.55, -0.25]
    poses = []
    srv.node.create_subscription(PoseStamped, '/puma560/ee_pose', poses.append, 10)
    pub = srv.node.create_publisher(JointState, '/puma560/joint_states', 10)
    msg = JointState(name=list(reversed(robot.joint_names)), position=state[::-1])

    def accepted():
        pub.publish(msg)
        return poses
    wait_until(accepted, 20.0, srv.executor, 'ee_pose of the published joint_states')
    res = srv.call('puma560/ik', ik_request(T, ComputeIK.Request.POSE, seeds=1))
    ref = robot.ik(T, q0=state, seeds=1)
    assert res.success and ref.success and res.seeds_tried == 1
    assert np.abs(np.array(res.positions) - ref.q).max() <= 1e-12
    assert res.iterations == ref.iterations
    assert ref.iterations != robot.ik(T, seeds=1).iterations    # so the seed was the state


def test_compute_ik_position_only_and_with_a_named_seed(srv):
    robot = load_robot('puma560')
    q_true = np.array([0.4, -0.6, 0.3, 0.2, 0.5, -0.1])
    T = robot.fk(q_true)
    names = list(reversed(robot.joint_names))
    seed = (q_true + 0.05)[::-1]
    res = srv.call('puma560/ik', ik_request(T, ComputeIK.Request.POSITION, seed, names))
    assert res.success, res.message
    assert np.linalg.norm(robot.fk(np.array(res.positions))[:3, 3] - T[:3, 3]) <= 1e-6
    assert math.isnan(res.orientation_error)
    # seeded next to the answer: the first seed converges
    assert res.seeds_tried == 1


def test_compute_ik_reports_failure_honestly_on_unreachable_poses(srv):
    robot = load_robot('puma560')
    for target, mode in ((np.eye(4), ComputeIK.Request.POSE),
                         (np.eye(4), ComputeIK.Request.POSITION)):
        target = target.copy()
        target[:3, 3] = [3.0, 0.5, 0.2]          # 3 m away: the puma reaches less than 1 m
        res = srv.call('puma560/ik', ik_request(target, mode, seeds=5))
        assert not res.success
        assert 'no solution within tol=1e-06 after 5 seed(s)' in res.message
        q = np.array(res.positions)
        assert q.shape == (6,) and res.seeds_tried == 5
        gap = np.linalg.norm(robot.fk(q)[:3, 3] - target[:3, 3])
        assert gap > 1.0 and res.residual >= gap - 1e-9    # the best it found, and it says so


def test_compute_ik_from_a_singular_seed(srv):
    robot = load_robot('lab_3dof')
    T = robot.fk([0.5, 1.0, 0.4])
    # q2 = 0 is singular for the lab arm: the damped step still moves off it
    res = srv.call('lab_3dof/ik', ik_request(T, ComputeIK.Request.PLANAR, [0.0, 0.0, 0.0]))
    assert res.success, res.message
    assert np.abs(robot.fk(np.array(res.positions))[:2, 3] - T[:2, 3]).max() <= 1e-6


def _bad(req, **changes):
    for key, v in changes.items():
        obj = req
        *path, last = key.split('__')
        for p in path:
            obj = getattr(obj, p)
        setattr(obj, last, v)
    return req


@pytest.mark.parametrize('robot, change, says', [
    ('lab_3dof', {'mode': 7}, 'mode: 7 is not one of POSE (0), POSITION (1), PLANAR (2)'),
    ('lab_3dof', {'target__header__frame_id': 'world'}, "'world' is not the base frame"),
    ('puma560', {'target__pose__position__x': float('nan')}, 'target.pose.position: not finite'),
    ('puma560', {'target__pose__orientation__w': 2.0}, 'quaternion norm'),
    ('puma560', {'target__pose__orientation__w': 0.0, 'target__pose__orientation__x': 0.0,
                 'target__pose__orientation__y': 0.0, 'target__pose__orientation__z': 0.0},
     'all zero (no orientation), but mode pose needs one'),
    ('puma560', {'mode': 2}, 'puma560: planar IK is defined for planar arms only'),
    ('puma560', {'seed': [0.0] * 5}, 'puma560: expected 6 joint values'),
    ('puma560', {'seed': [0.0, 0.0, 0.0, 0.0, 0.0, float('nan')]}, 'q is not finite'),
    ('lab_3dof', {'seed': [0.0, 0.0, 50.0]}, 'is outside its position limits'),
    ('lab_3dof', {'seed': [0.0, 0.0, 0.0], 'seed_names': ['joint1', 'joint2', 'x']},
     "seed_names: unknown joint name(s) ['x']"),
    ('lab_3dof', {'tolerance': -1.0}, 'tolerance: must be a positive number'),
    ('lab_3dof', {'seeds': -3}, 'seeds: must not be negative'),
    ('lab_3dof', {'seeds': 100000, 'max_iterations': 100000},
     'seeds x max_iterations = 100000 x 100000'),
])
def test_compute_ik_refuses_bad_requests(srv, robot, change, says):
    r = load_robot(robot)
    mode = ComputeIK.Request.PLANAR if r.planar else ComputeIK.Request.POSE
    req = _bad(ik_request(r.fk(np.zeros(r.n) + 0.3), mode), **change)
    res = srv.call(f'{robot}/ik', req)
    assert not res.success and says in res.message, res.message
    assert not res.positions
    assert srv.call(f'{robot}/ik', ik_request(r.fk(np.zeros(r.n) + 0.3), mode)).success


# -- plan ---------------------------------------------------------------------------------------

def cli_plan(spec, rate):
    r = subprocess.run([sys.executable, '-m', 'trajectory_planner.cli', 'plan', spec,
                        '--rate', str(rate)], capture_output=True, text=True, cwd=ROOT,
                       timeout=300, env=dict(os.environ))
    return r


def assert_same_samples(res, doc):
    tr = res.trajectory
    assert list(tr.joint_names) == doc['joint_names']
    assert res.duration == doc['duration']
    assert len(tr.points) == len(doc['points'])
    t = np.array([p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec for p in tr.points])
    t_ref = np.array([p['time_from_start'] for p in doc['points']])
    assert np.abs(t - t_ref).max() <= 0.5e-9 + 1e-15 * np.abs(t_ref).max()  # Duration: 1 ns
    for field in ('positions', 'velocities', 'accelerations'):
        ours = np.array([list(getattr(p, field)) for p in tr.points])
        ref = np.array([p[field] for p in doc['points']])
        assert np.array_equal(ours, ref), field          # the same doubles


def spec_fields(spec):
    """A PlanTrajectory request with a joint-space spec's fields as fields, the rest as text."""
    spec = dict(spec)
    req = PlanTrajectory.Request(rate=50.0)
    req.profile = spec.pop('profile')
    req.robot = spec.pop('robot', '')
    req.waypoints.joint_names = spec.pop('joint_names', [])
    wps = spec.pop('waypoints')
    for w in wps:
        p = JointTrajectoryPoint(positions=[number(v, 'x') for v in w['positions']])
        if 'time' in w:
            p.time_from_start = sec_to_duration(number(w['time'], 'time'))
        for key in ('velocities', 'accelerations'):
            if key in w:
                setattr(p, key, [number(v, key) for v in w[key]])
        req.waypoints.points.append(p)
    lim = spec.pop('limits', {})
    for key, field in (('velocity', 'max_velocity'), ('acceleration', 'max_acceleration'),
                       ('jerk', 'max_jerk')):
        if key in lim:
            v = lim[key] if isinstance(lim[key], list) else [lim[key]]
            setattr(req, field, [number(x, key) for x in v])
    for key in ('via_velocities', 'timing'):
        setattr(req, key, spec.pop(key, ''))
    req.cruise_velocity = [number(v, 'v') for v in spec.pop('cruise_velocity', [])]
    req.spec = yaml.safe_dump(spec) if spec else ''
    return req


@pytest.mark.parametrize('name', SPECS)
def test_plan_returns_the_samples_of_the_cli(srv, name):
    rate = 50.0
    cli = cli_plan(f'config/{name}', rate)
    assert cli.returncode == 0, cli.stderr
    doc = json.loads(cli.stdout)
    text = (ROOT / 'config' / name).read_text()
    res = srv.call('plan', PlanTrajectory.Request(spec=text, rate=rate))
    assert res.success, res.message
    assert_same_samples(res, doc)
    assert list(res.warnings) == [line.split('warning: ', 1)[1]
                                  for line in cli.stderr.splitlines() if 'warning: ' in line]
    spec = yaml.safe_load(text)
    if 'waypoints' in spec:                 # joint space: the same spec as request fields
        res = srv.call('plan', spec_fields(spec))
        assert res.success, res.message
        assert_same_samples(res, doc)


def test_plan_default_rate_is_the_clis(srv):
    cli = cli_plan('config/task_b.yaml', 100)
    res = srv.call('plan', PlanTrajectory.Request(spec=(ROOT / 'config/task_b.yaml').read_text()))
    assert res.success and len(res.trajectory.points) == 501
    assert_same_samples(res, json.loads(cli.stdout))


TASK_B = (ROOT / 'config/task_b.yaml').read_text()


@pytest.mark.parametrize('spec', [
    'profile: cubic\nwaypoints: [{time: 0, positions: [0, 0]}, {time: 1, positions: [1]}]\n',
    'profile: cubic\nwaypoints: [{time: 0, positions: [0]}, {time: 1, positions: [.nan]}]\n',
    'profile: cubics\nwaypoints: []\n',
    'profile: cubic\nwaypoints: [{positions: [0]}, {time: 1, positions: [1]}]\n',
    'robot: lab_3dof\nprofile: cubic\nwaypoints: [{time: 0, positions: [0, 0, 0]}, '
    '{time: 1, positions: [0, 0, 9]}]\n',
    'profile: [cubic\n',
    'a: &a [1, 1]\nb: &b [*a, *a]\nc: &c [*b, *b]\nd: &d [*c, *c]\ne: &e [*d, *d]\n'
    'f: &f [*e, *e]\ng: &g [*f, *f]\nh: &h [*g, *g]\ni: &i [*h, *h]\nj: &j [*i, *i]\n'
    'k: &k [*j, *j]\nl: &l [*k, *k]\nm: &m [*l, *l]\nn: &n [*m, *m]\no: &o [*n, *n]\n'
    'p: &p [*o, *o]\nq: &q [*p, *p]\nr: &r [*q, *q]\ns: &s [*r, *r]\nt: &t [*s, *s]\n'
    'u: [*t, *t]\n',
    '- 1\n- 2\n',
], ids=['wrong-length', 'nan', 'unknown-profile', 'half-timed', 'outside-limits', 'malformed',
        'billion-laughs', 'not-a-mapping'])
def test_plan_refuses_bad_specs_with_the_clis_message(srv, spec, tmp_path):
    path = tmp_path / 'bad.yaml'
    path.write_text(spec)
    cli = cli_plan(str(path), 50)
    assert cli.returncode == 2
    line = cli.stderr.strip().splitlines()[-1]
    assert line.startswith('trajectory-planner plan: error: ')
    res = srv.call('plan', PlanTrajectory.Request(spec=spec))
    assert not res.success and not res.trajectory.points
    want = line.split('error: ', 1)[1].replace(str(path), 'spec')
    assert res.message == want
    assert srv.call('plan', PlanTrajectory.Request(spec=TASK_B)).success


def test_plan_refuses_bad_requests(srv):
    def refused(req, says):
        res = srv.call('plan', req)
        assert not res.success and says in res.message, res.message

    refused(PlanTrajectory.Request(spec=TASK_B, rate=1e5),
            'rate: 100000 Hz over 5 s would give 5e+05 samples (at most 100000)')
    refused(PlanTrajectory.Request(spec=TASK_B, rate=float('nan')),
            'rate: must be a positive number of Hz, got nan')
    refused(PlanTrajectory.Request(spec=TASK_B, rate=-5.0), 'rate: must be a positive number')
    refused(PlanTrajectory.Request(spec=TASK_B, profile='quintic'),
            'profile: given both in spec and as a request field')
    refused(PlanTrajectory.Request(), 'profile: missing')
    many = PlanTrajectory.Request(profile='spline')
    many.waypoints.points = [JointTrajectoryPoint(positions=[0.0])] * 1001
    refused(many, 'waypoints: 1001 points, more than the maximum of 1000')
    bad = PlanTrajectory.Request(profile='cubic', max_velocity=[1.0, -1.0])
    bad.waypoints.points = [JointTrajectoryPoint(positions=[0.0, 0.0]),
                            JointTrajectoryPoint(positions=[1.0, 1.0])]
    refused(bad, 'limits.velocity[1]: must be positive, got -1')
    untimed = PlanTrajectory.Request(profile='cubic')
    untimed.waypoints.points = [JointTrajectoryPoint(positions=[0.0]),
                                JointTrajectoryPoint(positions=[1.0])]
    refused(untimed, 'limits: limit-driven timing (waypoint times omitted) needs velocity and '
                     'acceleration limits')     # no times and no limits: the CLI's refusal
    assert 'Traceback' not in srv.log('planner')
