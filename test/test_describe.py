"""robot_description: the URDF generated for DH robots (the lab arm: modified DH; puma560, the
UR5e's DH table, an arm with a prismatic joint: standard DH) gives the robot's FK and link
frames to 1e-12, read back by our URDF loader and by an independent URDF library (yourdfpy)."""
import io
import math

import numpy as np
import pytest
import yourdfpy

from trajectory_planner.kinematics import Robot, load_robot
from trajectory_planner.kinematics.describe import robot_to_urdf, urdf_text
from trajectory_planner.kinematics.loaders import ROBOTS_DIR, urdf_source
from trajectory_planner.kinematics.rotations import rpy_from_matrix, rpy_matrix

RNG = np.random.default_rng(5)


def _samples(robot, count=50):
    lo, hi = robot.limits.position[:, 0], robot.limits.position[:, 1]
    lo = np.where(np.isfinite(lo), lo, -math.pi)
    hi = np.where(np.isfinite(hi), hi, math.pi)
    return RNG.uniform(lo, hi, (count, robot.n))


def _standard_dh_arm():
    # a standard-DH arm with a prismatic joint, offsets, a base and a tool: link frames sit at
    # the far ends of the links, so the URDF needs the fixed linkI_frame joints
    joints = [
        {'name': 'j1', 'type': 'revolute', 'theta_offset': 0.3, 'd': 0.4, 'a': 0.1,
         'alpha': math.pi / 2,
         'limits': {'position': [-2.5, 2.5], 'velocity': 1.0, 'acceleration': 2.0}},
        {'name': 'j2', 'type': 'prismatic', 'theta': -0.2, 'd_offset': 0.05, 'a': 0.3,
         'alpha': 0.0,
         'limits': {'position': [0.0, 0.5], 'velocity': 0.2, 'acceleration': 1.0}},
        {'name': 'j3', 'type': 'revolute', 'd': 0.0, 'a': 0.25,
         'alpha': -math.pi / 3,
         'limits': {'position': [-3.0, 3.0], 'velocity': 2.0, 'acceleration': 4.0}},
    ]
    return Robot.from_dh(joints, convention='standard', name='std_arm',
                         tool={'d': 0.07, 'a': 0.01, 'alpha': 0.2, 'theta': 0.1})


def _ur5e_dh():
    # the UR5e's standard DH table (Universal Robots' published parameters); its FK is the
    # builtin ur5e URDF's (test_kinematics checks that)
    lim = {'position': [-2 * math.pi, 2 * math.pi], 'velocity': math.pi, 'acceleration': 5.0}
    rows = [(0.1625, 0.0, math.pi / 2), (0.0, -0.425, 0.0), (0.0, -0.3922, 0.0),
            (0.1333, 0.0, math.pi / 2), (0.0997, 0.0, -math.pi / 2), (0.0996, 0.0, 0.0)]
    return Robot.from_dh([{'name': f'joint{i + 1}', 'd': d, 'a': a, 'alpha': al, 'limits': lim}
                          for i, (d, a, al) in enumerate(rows)],
                         convention='standard', name='ur5e_dh')


@pytest.mark.parametrize('make', [lambda: load_robot('lab_3dof'), lambda: load_robot('puma560'),
                                  _ur5e_dh, _standard_dh_arm],
                         ids=['lab_3dof', 'puma560', 'ur5e_dh', 'standard'])
def test_generated_urdf_has_the_dh_fk(make):
    robot = make()
    text = robot_to_urdf(robot)
    ours = Robot.from_urdf(text, 'base_link', 'tool0')
    assert ours.joint_names == robot.joint_names and ours.joint_types == robot.joint_types
    np.testing.assert_array_equal(ours.limits.position, robot.limits.position)
    np.testing.assert_array_equal(ours.limits.velocity, robot.limits.velocity)
    urdf = yourdfpy.URDF.load(io.StringIO(text), load_meshes=False, build_scene_graph=True)
    assert sorted(urdf.actuated_joint_names) == sorted(robot.joint_names)
    for q in _samples(robot):
        frames = robot.fk_frames(q)
        np.testing.assert_allclose(ours.fk(q), frames[-1], atol=1e-12)
        urdf.update_cfg(dict(zip(robot.joint_names, q)))
        np.testing.assert_allclose(urdf.get_transform('tool0', 'base_link'), frames[-1],
                                   atol=1e-12)
        for i in range(robot.n):     # every link frame is a URDF link
            np.testing.assert_allclose(urdf.get_transform(f'link{i + 1}', 'base_link'),
                                       frames[i + 1], atol=1e-12)


@pytest.mark.parametrize('make', [lambda: load_robot('lab_3dof'), lambda: load_robot('puma560'),
                                  _standard_dh_arm], ids=['lab_3dof', 'puma560', 'standard'])
def test_generated_urdf_draws_the_arm_as_sticks_between_the_joints(make):
    # every cylinder runs from its link's origin to the origin of the next joint's frame (or the
    # tool's), as yourdfpy places them: together they draw the chain base -> tool
    robot = make()
    urdf = yourdfpy.URDF.load(io.StringIO(robot_to_urdf(robot)), load_meshes=False,
                              build_scene_graph=True)
    q = _samples(robot, 1)[0]
    # a prismatic joint's travel is a gap between two rigid sticks: the chain is drawn at 0
    q[np.array(robot.joint_types) == 'prismatic'] = 0.0
    urdf.update_cfg(dict(zip(robot.joint_names, q)))
    ends = []
    for link in urdf.robot.links:
        for vis in link.visuals:
            cyl = vis.geometry.cylinder
            T = urdf.get_transform(link.name, 'base_link') @ vis.origin
            half = 0.5 * cyl.length * T[:3, 2]
            ends.append((T[:3, 3] - half, T[:3, 3] + half))
    # the chain's joint origins in the world: the child frames of the moving joints, and tool0
    moving = [j.child for j in urdf.robot.joints if j.type != 'fixed']
    points = [urdf.get_transform('base_link', 'base_link')[:3, 3]]
    points += [urdf.get_transform(c, 'base_link')[:3, 3] for c in moving]
    points.append(urdf.get_transform('tool0', 'base_link')[:3, 3])
    segments = [(a, b) for a, b in zip(points, points[1:]) if np.linalg.norm(b - a) > 1e-9]
    assert len(ends) == len(segments) > 0
    for (a, b), (c, d) in zip(segments, ends):
        np.testing.assert_allclose(c, a, atol=1e-12)
        np.testing.assert_allclose(d, b, atol=1e-12)


def test_urdf_robots_are_passed_through():
    path = f'{ROBOTS_DIR}/ur5e.urdf'
    assert urdf_source('ur5e') == path and urdf_source(path) == path
    assert urdf_source('lab_3dof') is None and urdf_source('no such robot') is None
    with open(path, encoding='utf-8') as fh:
        assert urdf_text(load_robot('ur5e'), urdf_source('ur5e')) == fh.read()


@pytest.mark.parametrize('rpy', [(0.1, -0.4, 2.0), (-3.0, 1.2, -0.3), (0.0, math.pi / 2, 0.7),
                                 (0.0, -math.pi / 2, -2.2)])
def test_rpy_from_matrix_inverts_rpy_matrix(rpy):
    R = rpy_matrix(*rpy)
    np.testing.assert_allclose(rpy_matrix(*rpy_from_matrix(R)), R, atol=1e-15)
