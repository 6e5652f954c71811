"""URDF semantics as robot_state_publisher reads them: placeholder limits, errors in URDF terms."""

import math

import numpy as np
import pytest

from trajectory_planner.errors import KinematicsError
from trajectory_planner.kinematics import load_urdf


def _robot(limits, jtype='revolute'):
    return (f'<robot name="t"><link name="a"/><link name="b"/><link name="c"/>'
            f'<joint name="j1" type="{jtype}"><parent link="a"/><child link="b"/>'
            f'<axis xyz="0 0 1"/>{limits}</joint>'
            f'<joint name="j2" type="revolute"><parent link="b"/><child link="c"/>'
            f'<origin xyz="1 0 0"/><limit lower="-1" upper="1.5" velocity="2"/></joint>'
            f'</robot>')


@pytest.mark.parametrize('limit, position, velocity', [
    # issue 14 item 6: placeholders (common in published URDFs) are "no limit given"
    ('<limit lower="0" upper="0" velocity="0" effort="0"/>', (-math.inf, math.inf), math.inf),
    ('<limit effort="10" velocity="3"/>', (-math.inf, math.inf), 3.0),
    ('<limit lower="-2" upper="2" velocity="0"/>', (-2.0, 2.0), math.inf),
    ('<limit lower="-2" upper="2"/>', (-2.0, 2.0), math.inf),
])
def test_placeholder_limits_mean_no_limit(limit, position, velocity):
    r = load_urdf(_robot(limit))
    assert r.n == 2
    np.testing.assert_array_equal(r.limits.position, [position, (-1.0, 1.5)])
    np.testing.assert_array_equal(r.limits.velocity, [velocity, 2.0])
    np.testing.assert_array_equal(r.limits.acceleration, [math.inf, math.inf])
    # the kinematics are unaffected: j1 about z at the base, j2 1 m out
    np.testing.assert_allclose(r.fk([math.pi / 2, 0.0])[:3, 3], [0.0, 1.0, 0.0], atol=1e-15)


@pytest.mark.parametrize('limit, message', [
    ('<limit lower="1" upper="-1" velocity="1"/>', r'<limit lower="1" upper="-1">: lower is above'),
    ('<limit lower="-1" upper="1" velocity="-1"/>', r'<limit velocity="-1">: must not be neg'),
    ('<limit lower="x" upper="1" velocity="1"/>', r'<limit lower="x">: expected a number'),
])
def test_limit_errors_use_the_urdf_attribute_names(limit, message):
    with pytest.raises(KinematicsError, match=message) as exc:
        load_urdf(_robot(limit))
    assert "joint 'j1'" in str(exc.value) and 'limits.' not in str(exc.value)


def test_empty_robot_is_reported_as_empty():
    with pytest.raises(KinematicsError, match='has no <link> elements'):
        load_urdf('<robot name="empty"/>')


GRIPPER = '''<robot name="g"><link name="base"/><link name="arm"/><link name="left"/>
<link name="right"/><link name="tip"/>
<joint name="shoulder" type="revolute"><parent link="base"/><child link="arm"/>
  <axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="1"/></joint>
<joint name="finger_l" type="prismatic"><parent link="arm"/><child link="left"/>
  <origin xyz="1 0 0"/><axis xyz="0 1 0"/><limit lower="0" upper="0.04" velocity="0.2"/></joint>
<joint name="finger_r" type="prismatic"><parent link="arm"/><child link="right"/>
  <origin xyz="1 0 0"/><axis xyz="0 1 0"/><limit lower="-0.04" upper="0" velocity="0.2"/>
  <mimic joint="finger_l" multiplier="-2" offset="0.01"/></joint>
<joint name="tip_fixed" type="fixed"><parent link="right"/><child link="tip"/>
  <origin xyz="0.1 0 0"/></joint>
</robot>'''


def test_mimic_joint_is_dependent():
    # issue 14 item 6: a mimic joint is not a DOF; FK applies q = multiplier q_src + offset.
    # The chain base -> tip passes shoulder and finger_r (mimic of finger_l, off the chain)
    r = load_urdf(GRIPPER, 'base', 'tip')
    assert r.joint_names == ['shoulder', 'finger_l'] and r.n == 2
    assert r.chain_joint_names == ['shoulder', 'finger_r']
    np.testing.assert_array_equal(r.limits.position, [(-3, 3), (0, 0.04)])
    th, d = 0.7, 0.03
    y = -2 * d + 0.01                                     # finger_r's travel along the arm's y
    c, s = math.cos(th), math.sin(th)
    expected = np.array([1.1 * c - y * s, 1.1 * s + y * c, 0.0])
    np.testing.assert_allclose(r.fk([th, d])[:3, 3], expected, rtol=0, atol=1e-15)
    # Jacobian: the shoulder column by hand, finger_l's column is -2 times finger_r's axis;
    # and both against central finite differences of the FK
    J = r.jacobian([th, d])
    np.testing.assert_allclose(J[:3, 0], [-expected[1], expected[0], 0.0], atol=1e-15)
    np.testing.assert_allclose(J[:3, 1], -2 * np.array([-s, c, 0.0]), atol=1e-15)
    np.testing.assert_allclose(J[3:, 1], 0.0, atol=0)
    h = 1e-6
    for k in range(2):
        e = np.eye(2)[k] * h
        fd = (r.fk(np.array([th, d]) + e)[:3, 3] - r.fk(np.array([th, d]) - e)[:3, 3]) / (2 * h)
        np.testing.assert_allclose(J[:3, k], fd, atol=1e-9)
    # the batch functions agree with the single ones, and frames come per chain joint
    T, Jb = r.fk_jacobian_batch(np.array([[th, d], [0.0, 0.0]]))
    np.testing.assert_allclose(T[0], r.fk([th, d]), atol=1e-15)
    np.testing.assert_allclose(Jb[0], J, atol=1e-15)
    assert r.fk_frames([th, d]).shape == (4, 4, 4)


def test_mimic_of_a_mimic_is_refused():
    text = GRIPPER.replace('<limit lower="0" upper="0.04" velocity="0.2"/></joint>',
                           '<limit lower="0" upper="0.04" velocity="0.2"/>'
                           '<mimic joint="shoulder"/></joint>')
    with pytest.raises(KinematicsError, match='itself a mimic joint'):
        load_urdf(text, 'base', 'tip')
