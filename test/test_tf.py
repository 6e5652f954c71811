"""/tf and /tf_static from the kinematics node (robot_state_publisher's role): the transforms,
composed from the root along the chain, are the FK of the joint_states they are stamped with;
a short graph run's bag holds /tf, /tf_static and robot_description and rosbags reads them;
the node can take its robot from a robot_description topic."""

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
pytest.importorskip('tf2_msgs')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from helpers import InProcess, wait_until  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from tf2_msgs.msg import TFMessage  # noqa: E402

from trajectory_planner.kinematics import load_robot  # noqa: E402
from trajectory_planner.kinematics.describe import robot_to_urdf  # noqa: E402
from trajectory_planner.kinematics.loaders import ROBOTS_DIR  # noqa: E402
from trajectory_planner.ros.convert import joint_state_msg  # noqa: E402
from trajectory_planner.ros.graph import Graph, private_env  # noqa: E402

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE)
STARTUP = 60.0
UR5E_LINKS = ['shoulder_link', 'upper_arm_link', 'forearm_link', 'wrist_1_link', 'wrist_2_link',
              'wrist_3_link']


def quat_matrix(x, y, z, w):
    """Rotation matrix of a unit quaternion, written out here (not the package's)."""
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def edge(ts):
    """(parent, child, 4x4) of a TransformStamped (an rclpy or a rosbags message)."""
    T = np.eye(4)
    r, p = ts.transform.rotation, ts.transform.translation
    T[:3, :3] = quat_matrix(r.x, r.y, r.z, r.w)
    T[:3, 3] = (p.x, p.y, p.z)
    return ts.header.frame_id, ts.child_frame_id, T


def compose(static_msgs, dynamic_msg):
    """{child link: pose in the root} of the static transforms and one /tf message."""
    edges = {c: (p, T) for m in static_msgs for p, c, T in map(edge, m.transforms)}
    edges.update({c: (p, T) for p, c, T in map(edge, dynamic_msg.transforms)})

    def pose(link, depth=0):
        assert depth < 100, 'the transforms have a loop'
        if link not in edges:
            return np.eye(4)
        parent, T = edges[link]
        return pose(parent, depth + 1) @ T
    return {link: pose(link) for link in edges}


def stamp_ns(stamp):
    return stamp.sec * 10 ** 9 + stamp.nanosec


def check_frames(robot, poses, q, links, tol):
    """Every link frame and the tool of ``robot`` at ``q`` against the composed ``poses``."""
    F = robot.fk_frames(q)
    np.testing.assert_allclose(poses['tool0'], robot.fk(q), atol=tol, rtol=0)
    for i, link in enumerate(links):
        np.testing.assert_allclose(poses[link], F[i + 1], atol=tol, rtol=0)


# -- a live graph: sim_arm, kinematics and the recorder as processes ---------------------------

@pytest.fixture(scope='module')
def graph_run(tmp_path_factory):
    """Run planner, sim_arm, kinematics and the recorder, send a goal; collect joint_states,
    /tf and /tf_static here while the arm moves; stop the graph (the recorder finishes its
    bag)."""
    tmp = tmp_path_factory.mktemp('tf_graph')
    bag = tmp / 'bag'
    env = private_env(__import__('os').environ['ROS_DOMAIN_ID'])
    g = Graph(['planner', 'sim_arm', 'kinematics', 'recorder'], env=env, log_dir=tmp / 'logs',
              params={'sim_arm': {'initial_positions': [0.4, -0.7, 1.1]},
                      'recorder': {'output': str(bag)}})
    client = InProcess('tf_test_client')
    node, got, lock = client.cli, client.got, client.lock
    got['js'] = {}

    def keep_js(msg):
        with lock:
            got['js'][stamp_ns(msg.header.stamp)] = (list(msg.name), list(msg.position))
    node.create_subscription(JointState, 'joint_states', keep_js, 1000)
    client.subscribe('tf', TFMessage, '/tf', 1000)
    client.subscribe('static', TFMessage, '/tf_static', LATCHED)
    goal_pub = node.create_publisher(JointState, 'goal', 10)
    try:
        g.start()
        client.start()

        def recorder_subscribed():
            # the recorder, besides this client (and kinematics, planner), subscribes each topic
            # it records
            return all(node.count_subscribers(t) >= n for t, n in
                       (('/tf', 2), ('/tf_static', 2), ('joint_states', 4),
                        ('robot_description', 1), ('goal', 2)))
        wait_until(recorder_subscribed, STARTUP,
                   what=f'the recorder to subscribe /tf, /tf_static, robot_description '
                        f'(dead: {g.dead()}; recorder log: {g.log_tail("recorder", 5)})')

        with lock:
            n0 = len(got['tf'])

        def moved():
            with lock:
                return len({tuple(q) for _, q in got['js'].values()}) >= 5
        # the planner may not be ready for it yet (no joint_states taken, controller not
        # matched): the goal again every second until the arm moves
        goal = joint_state_msg(['joint1', 'joint2', 'joint3'], [-0.2, 0.5, 0.3])
        for _ in range(30):
            goal_pub.publish(goal)
            try:
                wait_until(moved, 1.0, what='the arm to move')
                break
            except AssertionError:
                continue

        def enough():         # 100 /tf since the recorder subscribed, while the arm moves
            with lock:
                moving = {tuple(q) for _, q in got['js'].values()}
                return len(got['tf']) >= n0 + 100 and got['static'] and len(moving) >= 50
        wait_until(enough, 30.0, what='100 /tf messages, /tf_static and the arm moving')
    finally:
        client.close()
        codes = g.stop(timeout=5.0, order=['planner', 'sim_arm', 'kinematics', 'recorder'])
    with lock:
        yield {'bag': bag, 'codes': codes, **got}


def test_tf_composed_equals_fk_of_joint_states(graph_run):
    robot = load_robot('lab_3dof')
    assert len(graph_run['static']) >= 1
    static = graph_run['static'][-1:]
    assert [(t.header.frame_id, t.child_frame_id) for t in static[0].transforms] == \
        [('link3', 'tool0')]
    checked = 0
    qs = set()
    for msg in graph_run['tf']:
        stamps = {stamp_ns(t.header.stamp) for t in msg.transforms}
        assert len(stamps) == 1               # one JointState, one stamp
        js = graph_run['js'].get(stamps.pop())
        if js is None:          # its joint_states came before this client's subscription
            continue
        names, q = js
        q = np.array([q[names.index(n)] for n in robot.joint_names])
        assert [t.child_frame_id for t in msg.transforms] == ['link1', 'link2', 'link3']
        check_frames(robot, compose(static, msg), q, ['link1', 'link2', 'link3'], 1e-9)
        checked += 1
        qs.add(tuple(q))
    assert checked >= 90 and len(qs) >= 40      # the arm moved while they were checked


def test_bag_holds_tf_and_robot_description_readable_by_rosbags(graph_run):
    from rosbags.highlevel import AnyReader
    assert graph_run['codes']['recorder'] == 0
    robot = load_robot('lab_3dof')
    msgs = {}
    with AnyReader([graph_run['bag']]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types['/tf'] == types['/tf_static'] == 'tf2_msgs/msg/TFMessage'
        assert types['/robot_description'] == 'std_msgs/msg/String'
        for conn, _, raw in reader.messages(
                [c for c in reader.connections if c.topic in ('/tf', '/tf_static',
                                                               '/robot_description',
                                                               '/joint_states')]):
            msgs.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
    assert msgs['/robot_description'][0].data == robot_to_urdf(robot)
    assert len(msgs['/tf_static']) == 1 and len(msgs['/tf']) >= 50
    js = {stamp_ns(m.header.stamp): m for m in msgs['/joint_states']}
    checked = 0
    for msg in msgs['/tf']:
        m = js.get(stamp_ns(msg.transforms[0].header.stamp))
        if m is not None:
            q = np.array([m.position[list(m.name).index(n)] for n in robot.joint_names])
            check_frames(robot, compose(msgs['/tf_static'], msg), q,
                         ['link1', 'link2', 'link3'], 1e-9)
            checked += 1
    assert checked >= 40


# -- in process: the robot from a robot_description topic --------------------------------------

class TopicHarness(InProcess):
    def __init__(self):
        super().__init__('tf_topic_client')
        self.node = self.add(__import__('trajectory_planner.ros.kinematics', fromlist=['x'])
                             .KinematicsNode(context=self.ctx, parameter_overrides=[
                                 Parameter('robot_source', value='topic'),
                                 Parameter('marker_rate', value=0.0)]))
        self.node.diag.min_interval = 0.0
        self.desc_pub = self.cli.create_publisher(String, 'robot_description', LATCHED)
        self.js_pub = self.cli.create_publisher(JointState, 'joint_states', 10)
        for key, typ, topic, qos in (('tf', TFMessage, '/tf', 100),
                                     ('static', TFMessage, '/tf_static', LATCHED),
                                     ('pose', PoseStamped, 'ee_pose', 100),
                                     ('diag', DiagnosticArray, '/diagnostics', 100)):
            self.subscribe(key, typ, topic, qos)
        self.start()
        self.ready(lambda: self.js_pub.get_subscription_count() > 0
                   and self.desc_pub.get_subscription_count() > 0, 20.0,
                   'the node and the client to match')


@pytest.fixture(scope='module')
def th():
    harness = TopicHarness()
    try:
        yield harness
    finally:
        harness.close()


def test_joint_states_wait_for_a_description(th):
    assert th.node.robot is None and not th.node.counts['rejected']
    n = th.node.counts['received']
    th.js_pub.publish(joint_state_msg(['joint1'], [0.0], stamp=1.0))
    wait_until(lambda: th.node.counts['received'] > n, 10.0, what='the joint_states')
    assert th.count('pose') == 0 and th.count('tf') == 0
    # the services refuse until there is a robot
    from trajectory_planner_interfaces.srv import ComputeFK
    fk = th.cli.create_client(ComputeFK, 'kinematics/compute_fk')
    try:
        wait_until(fk.service_is_ready, 20.0, what='kinematics/compute_fk')
        future = fk.call_async(ComputeFK.Request(positions=[0.0, 0.0, 0.0]))
        wait_until(future.done, 20.0, what='the compute_fk answer')
        res = future.result()
        assert not res.success and 'no robot yet' in res.message
    finally:
        th.cli.destroy_client(fk)


@pytest.mark.parametrize('name', ['puma560', 'ur5e'])
def test_robot_from_the_robot_description_topic(th, name):
    robot = load_robot(name)
    if name == 'ur5e':           # a URDF robot's file, passed through
        with open(f'{ROBOTS_DIR}/ur5e.urdf', encoding='utf-8') as fh:
            text, links = fh.read(), UR5E_LINKS
    else:
        text, links = robot_to_urdf(robot), [f'link{i + 1}' for i in range(robot.n)]
    n_static = th.count('static')
    th.desc_pub.publish(String(data=text))
    wait_until(lambda: th.node.robot is not None and th.node.robot.name == name
               and th.count('static') > n_static, 20.0,
               what=f'the node to take {name} from robot_description')
    assert th.node.joint_names == robot.joint_names
    static = [th.last('static')]
    lim = np.clip(robot.limits.position, -2.5, 2.5)
    q = np.random.default_rng(2).uniform(lim[:, 0], lim[:, 1])
    n = th.count('tf')
    th.js_pub.publish(joint_state_msg(robot.joint_names[::-1], q[::-1], stamp=77.25))
    wait_until(lambda: th.count('tf') > n and th.count('pose') > 0 and
               stamp_ns(th.last('pose').header.stamp) == 77_250_000_000, 10.0,
               what='/tf and ee_pose of the joint_states')
    tf = th.last('tf')
    assert {stamp_ns(t.header.stamp) for t in tf.transforms} == {77_250_000_000}
    check_frames(robot, compose(static, tf), q, links, 1e-9)
    p = th.last('pose').pose.position
    np.testing.assert_allclose([p.x, p.y, p.z], robot.fk(q)[:3, 3], atol=1e-12)


def test_unreadable_description_is_reported_and_the_robot_kept(th):
    before = th.node.robot
    assert before is not None         # from the test before
    th.desc_pub.publish(String(data='<robot name="broken"><link name="a"/>'))

    def reported():
        with th.lock:
            return [s for a in th.got['diag'] for s in a.status
                    if s.name == 'kinematics: robot_description' and 'not valid XML' in s.message]
    wait_until(reported, 10.0, what='the ERROR on robot_description')
    assert reported()[-1].level == b'\x02' and th.node.robot is before
