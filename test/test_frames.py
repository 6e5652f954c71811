"""The frame tree of /tf and /tf_static (kinematics/frames.py): the joint transforms of a URDF,
composed from the root, give the robot's FK and every link frame; batch quaternions."""
import math

import numpy as np
import pytest

from trajectory_planner.errors import KinematicsError
from trajectory_planner.kinematics import load_robot, load_urdf
from trajectory_planner.kinematics.describe import robot_to_urdf
from trajectory_planner.kinematics.frames import FrameTree
from trajectory_planner.kinematics.loaders import urdf_source
from trajectory_planner.kinematics.rotations import expm_so3, quaternion_from_matrix

RNG = np.random.default_rng(11)

# a tree: a mimic finger on a branch, a prismatic joint about a tilted axis, a fixed sensor
TREE_URDF = """<robot name="tree">
  <link name="world"/><link name="a"/><link name="b"/><link name="tip"/>
  <link name="finger"/><link name="sensor"/>
  <joint name="j1" type="revolute"><parent link="world"/><child link="a"/>
    <origin xyz="0 0 0.3" rpy="0.1 0 0"/><axis xyz="0 1 1"/>
    <limit lower="-2" upper="2" velocity="1"/></joint>
  <joint name="j2" type="prismatic"><parent link="a"/><child link="b"/>
    <origin xyz="0.2 0 0" rpy="0 0.3 -0.2"/><axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="0.5" velocity="1"/></joint>
  <joint name="tool" type="fixed"><parent link="b"/><child link="tip"/>
    <origin xyz="0 0 0.1" rpy="0 0 1.0"/></joint>
  <joint name="f" type="revolute"><parent link="a"/><child link="finger"/>
    <origin xyz="0 0.05 0"/><axis xyz="0 0 1"/><mimic joint="j1" multiplier="-2" offset="0.1"/>
    <limit lower="-5" upper="5" velocity="1"/></joint>
  <joint name="cam" type="fixed"><parent link="world"/><child link="sensor"/>
    <origin xyz="1 2 3" rpy="0.5 0.6 0.7"/></joint>
</robot>"""


def compose(tree, names, q):
    """{link: pose in the root} from the tree's static and moving transforms, by hand."""
    edges = {c: (p, T) for p, c, T in tree.static}
    index, T = tree.moving(names, q)
    edges.update({tree.children[k]: (tree.parents[k], M) for k, M in zip(index, T)})

    def pose(link):
        if link not in edges:
            return np.eye(4)
        parent, M = edges[link]
        return pose(parent) @ M
    return {link: pose(link) for link in edges}


@pytest.mark.parametrize('name', ['lab_3dof', 'puma560', 'ur5e'])
def test_frames_compose_to_the_robots_fk(name):
    robot = load_robot(name)
    source = urdf_source(name)
    tree = FrameTree.from_urdf(source if source else robot_to_urdf(robot))
    frames_names = ([f'link{i + 1}' for i in range(robot.n)] if source is None else
                    ['shoulder_link', 'upper_arm_link', 'forearm_link', 'wrist_1_link',
                     'wrist_2_link', 'wrist_3_link'])
    for q in RNG.uniform(-math.pi, math.pi, (30, robot.n)):
        poses = compose(tree, robot.joint_names, q)
        F = robot.fk_frames(q)
        np.testing.assert_allclose(poses['tool0'], robot.fk(q), atol=1e-12)
        for i, link in enumerate(frames_names):
            np.testing.assert_allclose(poses[link], F[i + 1], atol=1e-12)


def test_tree_with_mimic_prismatic_and_branches():
    tree = FrameTree.from_urdf(TREE_URDF)
    assert tree.joint_names == ('j1', 'f', 'j2')       # parents before children
    assert {(p, c) for p, c, _ in tree.static} == {('b', 'tip'), ('world', 'sensor')}
    robot = load_urdf(TREE_URDF, 'world', 'tip')
    q = np.array([0.7, 0.2])
    poses = compose(tree, ['j2', 'j1'], q[::-1])
    np.testing.assert_allclose(poses['tip'], robot.fk(q), atol=1e-12)
    # the finger by hand: origin of j1, rotation about (0,1,1)/sqrt 2, then the finger's origin
    # and a rotation about z by -2 q1 + 0.1
    j1 = np.eye(4)
    j1[:3, :3] = expm_so3(np.array([0, 1, 1]) / math.sqrt(2) * 0.7)
    o1 = np.eye(4)
    o1[2, 3] = 0.3
    o1[:3, :3] = expm_so3([0.1, 0, 0])
    fo = np.eye(4)
    fo[1, 3] = 0.05
    fr = np.eye(4)
    fr[:3, :3] = expm_so3([0, 0, -2 * 0.7 + 0.1])
    np.testing.assert_allclose(poses['finger'], o1 @ j1 @ fo @ fr, atol=1e-12)
    # joints not given are left out (robot_state_publisher publishes what it receives)
    index, _ = tree.moving(['j2'], [0.1])
    assert [tree.joint_names[k] for k in index] == ['j2']
    with pytest.raises(KinematicsError, match='2 joint names'):
        tree.moving(['j1', 'j2'], [0.1])


def test_batch_quaternions_match_the_scalar_ones():
    u = RNG.normal(size=(500, 3))
    w = u / np.linalg.norm(u, axis=1, keepdims=True) * RNG.uniform(0, math.pi, (500, 1))
    # half turns about the axes and a diagonal, the identity: every branch of the case split
    w[:5] = [[math.pi, 0, 0], [0, math.pi, 0], [0, 0, math.pi], [0, 0, 0],
             [math.pi / math.sqrt(2), math.pi / math.sqrt(2), 0]]
    R = expm_so3(w)
    Q = quaternion_from_matrix(R)
    assert Q.shape == (500, 4)
    np.testing.assert_allclose(Q, [quaternion_from_matrix(r) for r in R], atol=1e-15)
    # and the quaternion is the rotation's: (sin(th/2) u, cos(th/2)), w >= 0
    th = np.linalg.norm(w[5:], axis=1)
    ref = np.column_stack([np.sin(th / 2)[:, None] * w[5:] / th[:, None], np.cos(th / 2)])
    np.testing.assert_allclose(Q[5:], ref, atol=1e-12)
