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
