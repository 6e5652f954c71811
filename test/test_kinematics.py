"""Kinematics: FK against hand-derived and independently evaluated chains, Jacobians against
central differences, singularities derived by hand, IK round trips and honest failures."""
import math
import os
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from trajectory_planner.errors import KinematicsError
from trajectory_planner.kinematics import (
    ROBOTS_DIR,
    Robot,
    builtin_robots,
    expm_so3,
    load_robot,
    load_urdf,
    matrix_from_quaternion,
    quaternion_from_matrix,
    robot_from_dict,
    rotation_vector,
)

BUILTINS = ['lab_3dof', 'puma560', 'ur5e']
L1, L2, L3 = 0.5, 0.4, 0.2  # lengths chosen in robots/lab_3dof.yaml
PI = math.pi


def rand_q(robot, rng, size=None):
    lo, hi = robot.limits.position.T
    lo = np.maximum(lo, -PI)
    hi = np.minimum(hi, PI)
    return rng.uniform(lo, hi, size=None if size is None else (size, robot.n))


# ---------------------------------------------------------------- independent reference models

def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _tr(x, y, z):
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def ref_dh_frames(path, q):
    """Plain product of DH matrices read straight from the YAML file (revolute joints)."""
    data = yaml.safe_load(open(path))
    T = np.eye(4)
    frames = [T]
    for j, qi in zip(data['joints'], q):
        th = qi + j.get('theta_offset', 0.0)
        if data['convention'] == 'modified':
            A = _rx(j['alpha']) @ _tr(j['a'], 0, 0) @ _rz(th) @ _tr(0, 0, j['d'])
        else:
            A = _rz(th) @ _tr(0, 0, j['d']) @ _tr(j['a'], 0, 0) @ _rx(j['alpha'])
        T = T @ A
        frames.append(T)
    t = data.get('tool') or {}
    if data['convention'] == 'modified':
        A = (_rx(t.get('alpha', 0)) @ _tr(t.get('a', 0), 0, 0) @ _rz(t.get('theta', 0))
             @ _tr(0, 0, t.get('d', 0)))
    else:
        A = (_rz(t.get('theta', 0)) @ _tr(0, 0, t.get('d', 0)) @ _tr(t.get('a', 0), 0, 0)
             @ _rx(t.get('alpha', 0)))
    frames.append(T @ A)
    return frames


def ref_urdf_fk(text, q, tip):
    """Walk the URDF from the tip to the root with scipy rotations (fixed-axis xyz = rpy)."""
    root = ET.fromstring(text)
    by_child = {j.find('child').get('link'): j for j in root.findall('joint')}
    chain = []
    link = tip
    while link in by_child:
        j = by_child[link]
        chain.append(j)
        link = j.find('parent').get('link')
    chain.reverse()
    T = np.eye(4)
    k = 0
    for j in chain:
        o = j.find('origin')
        xyz = [float(v) for v in o.get('xyz', '0 0 0').split()] if o is not None else [0] * 3
        rpy = [float(v) for v in o.get('rpy', '0 0 0').split()] if o is not None else [0] * 3
        F = np.eye(4)
        F[:3, :3] = Rotation.from_euler('xyz', rpy).as_matrix()
        F[:3, 3] = xyz
        T = T @ F
        if j.get('type') == 'fixed':
            continue
        ax = j.find('axis')
        u = np.array([float(v) for v in ax.get('xyz').split()]) if ax is not None else np.eye(3)[0]
        u = u / np.linalg.norm(u)
        M = np.eye(4)
        if j.get('type') == 'prismatic':
            M[:3, 3] = q[k] * u
        else:
            M[:3, :3] = Rotation.from_rotvec(q[k] * u).as_matrix()
        T = T @ M
        k += 1
    return T


ODD_URDF = """<robot name="odd">
  <link name="world"/><link name="a"/><link name="b"/><link name="c"/><link name="d"/>
  <link name="e"/><link name="tip"/><link name="side"/>
  <joint name="j1" type="revolute"><parent link="world"/><child link="a"/>
    <origin xyz="0.1 -0.2 0.3" rpy="0.3 -0.4 1.1"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" velocity="1.5"/></joint>
  <joint name="j2" type="prismatic"><parent link="a"/><child link="b"/>
    <origin xyz="0 0.25 0" rpy="1.5707963267948966 0 0"/><axis xyz="1 1 0"/>
    <limit lower="-0.5" upper="0.5" velocity="0.3"/></joint>
  <joint name="fix" type="fixed"><parent link="b"/><child link="c"/>
    <origin xyz="0.05 0 0.1" rpy="0 0.7 0"/></joint>
  <joint name="j3" type="continuous"><parent link="c"/><child link="d"/>
    <origin xyz="0.3 0 0" rpy="0 0 -0.5"/><axis xyz="0.2 -0.3 0.9"/></joint>
  <joint name="j4" type="revolute"><parent link="d"/><child link="e"/>
    <origin xyz="0 0 0.2"/><axis xyz="-1 0 0"/><limit lower="-1" upper="1" velocity="2"/></joint>
  <joint name="tool" type="fixed"><parent link="e"/><child link="tip"/>
    <origin xyz="0.1 0.02 -0.03" rpy="3.14159 0.1 0.2"/></joint>
  <joint name="branch" type="fixed"><parent link="a"/><child link="side"/></joint>
</robot>"""


def numeric_jacobian(robot, q, h=1e-6):
    """Central differences: linear part dp/dq; angular part from skew(w) = dR/dq R^T."""
    J = np.zeros((6, robot.n))
    R = robot.fk(q)[:3, :3]
    for i in range(robot.n):
        dq = np.zeros(robot.n)
        dq[i] = h
        Tp, Tm = robot.fk(q + dq), robot.fk(q - dq)
        J[:3, i] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ R.T
        J[3:, i] = (W[2, 1], W[0, 2], W[1, 0])
    return J


# ---------------------------------------------------------------------------- builtins, FK

def test_builtins_listed_and_limits_shaped():
    assert set(BUILTINS) <= set(builtin_robots())
    for name in BUILTINS:
        r = load_robot(name)
        assert r.n == len(r.joint_names)
        assert r.limits.position.shape == (r.n, 2)
        assert r.limits.velocity.shape == (r.n,) and r.limits.acceleration.shape == (r.n,)
        assert np.all(r.limits.position[:, 0] < r.limits.position[:, 1])
        assert np.all(r.limits.velocity > 0) and np.all(np.isfinite(r.limits.acceleration))
    assert load_robot('ur5e').n == 6 and load_robot('puma560').n == 6


@pytest.mark.parametrize('q, xy, phi', [
    ((0, 0, 0), (L1 + L2 + L3, 0), 0.0),
    ((PI / 2, 0, 0), (0, L1 + L2 + L3), PI / 2),
    ((0, PI / 2, 0), (L1, -(L2 + L3)), -PI / 2),       # the 180 deg twist: joint 2 turns -z
    ((0, 0, PI / 2), (L1 + L2, -L3), -PI / 2),
    ((0, PI, 0), (L1 - L2 - L3, 0), PI),                # folded back
])
def test_lab_fk_hand_values(q, xy, phi):
    r = load_robot('lab_3dof')
    T = r.fk(q)
    np.testing.assert_allclose(T[:2, 3], xy, atol=1e-12)
    assert T[2, 3] == pytest.approx(0.0, abs=1e-12)
    # tool frame = Rz(phi) Rx(pi): z axis points down
    expect = np.diag([1.0, -1.0, -1.0])
    c, s = math.cos(phi), math.sin(phi)
    expect = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ expect
    np.testing.assert_allclose(T[:3, :3], expect, atol=1e-12)


def test_lab_fk_closed_form_random():
    r = load_robot('lab_3dof')
    rng = np.random.default_rng(1)
    for q in rng.uniform(-PI, PI, (50, 3)):
        a1, a2, a3 = q[0], q[0] - q[1], q[0] - q[1] - q[2]
        x = L1 * math.cos(a1) + L2 * math.cos(a2) + L3 * math.cos(a3)
        y = L1 * math.sin(a1) + L2 * math.sin(a2) + L3 * math.sin(a3)
        xyphi = r.task_pose(q)
        np.testing.assert_allclose(xyphi[:2], (x, y), atol=1e-12)
        assert math.remainder(xyphi[2] - a3, 2 * PI) == pytest.approx(0.0, abs=1e-12)
        # link frames: joint 2 sits at L1 (c1, s1), joint 3 at + L2 along a2
        F = r.fk_frames(q)
        np.testing.assert_allclose(F[2][:2, 3], (L1 * math.cos(a1), L1 * math.sin(a1)),
                                   atol=1e-12)
        np.testing.assert_allclose(
            F[3][:2, 3], (L1 * math.cos(a1) + L2 * math.cos(a2), L1 * math.sin(a1)
                          + L2 * math.sin(a2)), atol=1e-12)


@pytest.mark.parametrize('name', ['lab_3dof', 'puma560'])
def test_dh_fk_matches_plain_matrix_product(name):
    r = load_robot(name)
    path = os.path.join(ROBOTS_DIR, name + '.yaml')
    rng = np.random.default_rng(2)
    for q in rand_q(r, rng, 20):
        ref = ref_dh_frames(path, q)
        F = r.fk_frames(q)
        assert F.shape == (r.n + 2, 4, 4)
        for k in range(r.n + 2):
            np.testing.assert_allclose(F[k], ref[k], atol=1e-12)
        np.testing.assert_allclose(r.fk(q), ref[-1], atol=1e-12)


def test_puma_zero_pose_hand_value():
    # q = 0: upper arm (a2) along x0, forearm offset a3 along x, d4 up z0, shoulder offset d3
    # along -y0 (frame 1 has y1 = z0 and z1 = -y0 ... so d3 along z2 = -y0), base height d1.
    T = load_robot('puma560').fk(np.zeros(6))
    np.testing.assert_allclose(T[:3, 3], (0.4318 + 0.0203, -0.15005, 0.67183 + 0.4318),
                               atol=1e-12)
    np.testing.assert_allclose(T[:3, :3], np.eye(3), atol=1e-12)


def test_urdf_builtin_matches_reference_and_dh_table():
    r = load_robot('ur5e')
    text = open(os.path.join(ROBOTS_DIR, 'ur5e.urdf')).read()
    dh = robot_from_dict({'name': 'ur5e_dh', 'convention': 'standard', 'joints': [
        {'d': 0.1625, 'a': 0.0, 'alpha': PI / 2}, {'d': 0.0, 'a': -0.425, 'alpha': 0.0},
        {'d': 0.0, 'a': -0.3922, 'alpha': 0.0}, {'d': 0.1333, 'a': 0.0, 'alpha': PI / 2},
        {'d': 0.0997, 'a': 0.0, 'alpha': -PI / 2}, {'d': 0.0996, 'a': 0.0, 'alpha': 0.0}]})
    rng = np.random.default_rng(3)
    for q in rand_q(r, rng, 20):
        np.testing.assert_allclose(r.fk(q), ref_urdf_fk(text, q, 'tool0'), atol=1e-12)
        np.testing.assert_allclose(r.fk(q), dh.fk(q), atol=1e-12)


def test_urdf_any_axis_prismatic_continuous_fixed():
    r = load_urdf(ODD_URDF, base_link='world', tip_link='tip')
    assert r.joint_names == ['j1', 'j2', 'j3', 'j4']
    assert r.joint_types == ['revolute', 'prismatic', 'continuous', 'revolute']
    np.testing.assert_allclose(r.limits.position[1], (-0.5, 0.5))
    assert np.all(np.isinf(r.limits.position[2]))
    assert r.limits.velocity[0] == 1.5 and np.isinf(r.limits.acceleration).all()
    assert not r.planar
    rng = np.random.default_rng(4)
    for q in rng.uniform(-1, 1, (20, 4)) * (1, 0.5, 3, 1):
        np.testing.assert_allclose(r.fk(q), ref_urdf_fk(ODD_URDF, q, 'tip'), atol=1e-12)
        np.testing.assert_allclose(r.jacobian(q), numeric_jacobian(r, q), atol=1e-7)
    # link frames are the child links of the movable joints
    q = np.array([0.3, 0.2, -1.0, 0.4])
    F = r.fk_frames(q)
    text = ODD_URDF.replace('<joint name="tool"', '<joint name="tool0x"')
    np.testing.assert_allclose(F[4], ref_urdf_fk(text, q, 'e'), atol=1e-12)
    np.testing.assert_allclose(F[2], ref_urdf_fk(text, q, 'b'), atol=1e-12)


def test_prismatic_dh_both_conventions():
    joints = [{'alpha': 0.0, 'a': 0.0, 'd': 0.1},
              {'type': 'prismatic', 'alpha': PI / 2, 'a': 0.3, 'd': 0.05, 'theta': 0.2,
               'limits': {'position': [0, 1], 'velocity': 0.5, 'acceleration': 1}},
              {'alpha': -PI / 2, 'a': 0.1, 'd': 0.0, 'theta_offset': 0.3}]
    rng = np.random.default_rng(5)
    for conv in ('modified', 'standard'):
        r = Robot.from_dh(joints, convention=conv, tool={'a': 0.1, 'd': 0.05})
        assert r.joint_types == ['revolute', 'prismatic', 'revolute']
        for q in rng.uniform(0, 1, (10, 3)):
            # independent product with the prismatic value added to d and theta fixed
            T = np.eye(4)
            for j, qi in zip(joints, q):
                pr = j.get('type') == 'prismatic'
                th = j.get('theta', 0.0) if pr else qi + j.get('theta_offset', 0.0)
                d = j['d'] + (qi if pr else 0.0)
                if conv == 'modified':
                    T = T @ _rx(j['alpha']) @ _tr(j['a'], 0, 0) @ _rz(th) @ _tr(0, 0, d)
                else:
                    T = T @ _rz(th) @ _tr(0, 0, d) @ _tr(j['a'], 0, 0) @ _rx(j['alpha'])
            if conv == 'modified':
                T = T @ _tr(0.1, 0, 0) @ _tr(0, 0, 0.05)
            else:
                T = T @ _tr(0, 0, 0.05) @ _tr(0.1, 0, 0)
            np.testing.assert_allclose(r.fk(q), T, atol=1e-12)
            np.testing.assert_allclose(r.jacobian(q), numeric_jacobian(r, q), atol=1e-7)


def test_quaternion_matches_scipy():
    rng = np.random.default_rng(6)
    for R in Rotation.random(200, random_state=7).as_matrix():
        q = quaternion_from_matrix(R)
        ref = Rotation.from_matrix(R).as_quat()  # x, y, z, w
        ref = -ref if ref[3] < 0 else ref
        np.testing.assert_allclose(q, ref, atol=1e-12)
        v = rotation_vector(R)
        np.testing.assert_allclose(Rotation.from_rotvec(v).as_matrix(), R, atol=1e-10)
    for ang in (PI, PI - 1e-6, 1e-9):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        R = Rotation.from_rotvec(ang * u).as_matrix()
        np.testing.assert_allclose(Rotation.from_rotvec(rotation_vector(R)).as_matrix(), R,
                                   atol=1e-9)
    p, quat = load_robot('puma560').position_quaternion(np.zeros(6))
    np.testing.assert_allclose(quat, (0, 0, 0, 1), atol=1e-12)


def test_rotation_vector_batch_expm_and_quaternion_matrix_are_inverses():
    rng = np.random.default_rng(8)
    u = rng.normal(size=(7, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    ang = np.array([0.0, 1e-9, 1e-5, 0.7, 2.5, PI - 1e-6, PI])
    R = Rotation.from_rotvec(ang[:, None] * u).as_matrix()
    np.testing.assert_allclose(expm_so3(ang[:, None] * u), R, atol=1e-12)
    np.testing.assert_allclose(expm_so3(ang[3] * u[3]), R[3], atol=1e-12)
    V = rotation_vector(R)
    assert V.shape == (7, 3)
    np.testing.assert_allclose(V, [rotation_vector(r) for r in R], atol=1e-12)
    np.testing.assert_allclose(expm_so3(V), R, atol=1e-9)
    for r in Rotation.random(50, random_state=9).as_matrix():
        np.testing.assert_allclose(matrix_from_quaternion(quaternion_from_matrix(r)), r,
                                   atol=1e-12)
        np.testing.assert_allclose(matrix_from_quaternion(-2.0 * quaternion_from_matrix(r)), r,
                                   atol=1e-12)


@pytest.mark.parametrize('name', BUILTINS)
def test_batch_equals_single(name):
    r = load_robot(name)
    Q = rand_q(r, np.random.default_rng(8), 9000)   # more than one block
    T = r.fk_batch(Q)
    T2, J = r.fk_jacobian_batch(Q)
    F = r.fk_frames_batch(Q[:5])
    for i in (0, 4095, 4096, 8999):
        np.testing.assert_allclose(T[i], r.fk(Q[i]), atol=1e-13)
        np.testing.assert_allclose(J[i], r.jacobian(Q[i]), atol=1e-13)
    np.testing.assert_array_equal(T, T2)
    np.testing.assert_allclose(F[3], r.fk_frames(Q[3]), atol=1e-13)
    np.testing.assert_allclose(r.jacobian_batch(Q[:3]), J[:3])
    m = r.manipulability(Q[:4])
    np.testing.assert_allclose(m, [r.manipulability(q) for q in Q[:4]], rtol=1e-10)


# --------------------------------------------------------------------------------- Jacobians

@pytest.mark.parametrize('name', BUILTINS)
def test_jacobian_matches_central_differences(name):
    r = load_robot(name)
    rng = np.random.default_rng(9)
    for q in rand_q(r, rng, 25):
        J = r.jacobian(q)
        assert J.shape == (6, r.n)
        np.testing.assert_allclose(J, numeric_jacobian(r, q), atol=1e-7)
    Q = rand_q(r, rng, 5)
    Jb = r.jacobian_batch(Q)
    assert Jb.shape == (5, 6, r.n)
    for q, Jq in zip(Q, Jb):
        np.testing.assert_allclose(Jq, numeric_jacobian(r, q), atol=1e-7)


def test_lab_task_jacobian_central_differences_and_closed_form():
    r = load_robot('lab_3dof')
    assert r.planar
    rng = np.random.default_rng(10)
    h = 1e-6
    for q in rng.uniform(-PI, PI, (25, 3)):
        Jt = r.task_jacobian(q)
        fd = np.zeros((3, 3))
        for i in range(3):
            dq = np.zeros(3)
            dq[i] = h
            d = r.task_pose(q + dq) - r.task_pose(q - dq)
            d[2] = math.remainder(d[2], 2 * PI)
            fd[:, i] = d / (2 * h)
        np.testing.assert_allclose(Jt, fd, atol=1e-7)
        # closed form: phi = q1 - q2 - q3, so the last row is (1, -1, -1) -- not the lab's
        # (-1, 1, 0)
        a1, a2, a3 = q[0], q[0] - q[1], q[0] - q[1] - q[2]
        s = (L1 * math.sin(a1), L2 * math.sin(a2), L3 * math.sin(a3))
        c = (L1 * math.cos(a1), L2 * math.cos(a2), L3 * math.cos(a3))
        expect = [[-sum(s), s[1] + s[2], s[2]], [sum(c), -(c[1] + c[2]), -c[2]], [1, -1, -1]]
        np.testing.assert_allclose(Jt, expect, atol=1e-12)
    Jb = r.task_jacobian_batch(rng.uniform(-PI, PI, (4, 3)))
    assert Jb.shape == (4, 3, 3)
    with pytest.raises(KinematicsError, match='planar'):
        load_robot('puma560').task_jacobian(np.zeros(6))


# ---------------------------------------------------------------------------- singularities

def lab_lost_direction(q):
    """Hand derivation at q2 in {0, pi}: the wrist point W = p - L3 (cos a3, sin a3) cannot
    move along r = (c1, s1); r.v_p - L3 phidot r.(-sin a3, cos a3) = 0 gives the left null
    vector n = (c1, s1, -L3 sin(q1 - a3)) = (c1, s1, -L3 sin(q2 + q3))."""
    n = np.array([math.cos(q[0]), math.sin(q[0]), -L3 * math.sin(q[1] + q[2])])
    return n / np.linalg.norm(n)


def test_lab_manipulability_closed_form():
    # det of the (x, y, phi) Jacobian = -L1 L2 sin q2 (independent of q1, q3 and L3)
    r = load_robot('lab_3dof')
    rng = np.random.default_rng(11)
    for q in rng.uniform(-PI, PI, (30, 3)):
        assert np.linalg.det(r.task_jacobian(q)) == pytest.approx(
            -L1 * L2 * math.sin(q[1]), abs=1e-12)
        assert r.manipulability(q) == pytest.approx(L1 * L2 * abs(math.sin(q[1])), abs=1e-12)


@pytest.mark.parametrize('q2', [0.0, PI, -PI])
def test_lab_singular_configurations(q2):
    r = load_robot('lab_3dof')
    rng = np.random.default_rng(12)
    for q1, q3 in rng.uniform(-PI, PI, (10, 2)):
        q = (q1, q2, q3)
        s = r.singularity(q)
        assert s.singular and s.manipulability < 1e-12 and s.sigma_min < 1e-12
        assert s.rows == [0, 1, 5]
        n = lab_lost_direction(q)
        assert abs(abs(np.dot(s.lost_direction, n)) - 1) < 1e-9
        # and it really is lost: n^T J = 0
        np.testing.assert_allclose(n @ r.task_jacobian(q), 0, atol=1e-12)


def test_lab_report_claims_checked():
    r = load_robot('lab_3dof')
    # (0, 0, -1): q2 = 0, links 1 and 2 stretched -> singular
    assert r.singularity((0, 0, -1)).singular
    # (-pi/2, -pi/2, 0): the report says det J = 0; in fact |det| = L1 L2, the largest value
    s = r.singularity((-PI / 2, -PI / 2, 0))
    assert not s.singular
    assert s.manipulability == pytest.approx(L1 * L2, rel=1e-12)
    # (-pi/2, pi/2, 0.1): the report calls it close to a singularity; it is as far as any
    s = r.singularity((-PI / 2, PI / 2, 0.1))
    assert not s.singular and s.manipulability == pytest.approx(L1 * L2, rel=1e-12)
    assert s.condition < 10
    Jt = r.task_jacobian((-PI / 2, -PI / 2, 0))
    np.testing.assert_allclose(Jt, [[L1, 0, 0], [L2 + L3, -(L2 + L3), -L3], [1, -1, -1]],
                               atol=1e-12)


@pytest.mark.parametrize('eps', [1e-3, 1e-4])
def test_lab_near_singular(eps):
    r = load_robot('lab_3dof')
    q = (0.4, eps, -0.7)
    s = r.singularity(q)
    assert not s.singular                               # relative tolerance 1e-6
    assert s.manipulability == pytest.approx(L1 * L2 * math.sin(eps), rel=1e-9)
    assert s.condition > 0.1 / eps
    assert s.sigma_min == pytest.approx(s.manipulability / np.prod(s.singular_values[:2]),
                                        rel=1e-9)
    # the weak direction tends to the one lost at q2 = 0
    assert abs(np.dot(s.lost_direction, lab_lost_direction((0.4, 0.0, -0.7)))) > 1 - 10 * eps
    assert r.singularity(q, tol=10 * eps).singular
    # moving away raises manipulability monotonically
    m = [r.manipulability((0.4, x, -0.7)) for x in (eps, 10 * eps, 100 * eps)]
    assert m[0] < m[1] < m[2]


def test_lab_position_rows_singular_only_when_fully_aligned():
    r = load_robot('lab_3dof')
    assert r.singularity((0.3, 0, 0), rows='position').singular        # all stretched
    assert r.singularity((0.3, PI, PI), rows='position').singular      # folded, collinear
    assert not r.singularity((0.3, 0, 0.5), rows='position').singular  # link 3 can still help
    assert r.singularity((0.3, 0, 0.5)).singular                       # but not with phi


def test_puma_singularities():
    r = load_robot('puma560')
    a2, a3, d3, d4 = 0.4318, 0.0203, 0.15005, 0.4318
    rng = np.random.default_rng(13)
    for q in rng.uniform(-1, 1, (5, 6)):
        assert not r.singularity(q).singular or abs(math.sin(q[4])) < 1e-3
        # wrist: q5 = 0 aligns the axes of joints 4 and 6
        qw = q.copy()
        qw[4] = 0.0
        s = r.singularity(qw)
        assert s.singular
        # elbow: forearm stretched along the upper arm (d4 c3 + a3 s3 = 0)
        qe = q.copy()
        qe[2] = math.atan2(-d4, a3)
        # stretched: the wrist centre (frame 4 origin) is as far as it gets from the
        # shoulder (frame 1 origin, on the joint 2 axis) over all q3
        shoulder = r.fk_frames(qe)[1][:3, 3]
        dist = np.linalg.norm(r.fk_frames(qe)[4][:3, 3] - shoulder)
        far = max(np.linalg.norm(r.fk_frames(np.r_[qe[:2], x, qe[3:]])[4][:3, 3] - shoulder)
                  for x in np.linspace(-PI, PI, 721))
        assert dist >= far - 1e-9
        assert r.singularity(qe).singular
        # shoulder: wrist centre on the axis of joint 1 (offset by d3 sideways)
        qs = q.copy()
        qs[1] = _solve_shoulder(qs[2], a2, a3, d4)
        wc = r.fk_frames(qs)[4][:3, 3]
        assert math.hypot(wc[0], wc[1]) == pytest.approx(d3, abs=1e-9)
        assert r.singularity(qs).singular


def _solve_shoulder(q3, a2, a3, d4):
    """q2 with a2 c2 - d4 s23 + a3 c23 = 0 (the wrist-centre radial term), by bisection."""
    def f(q2):
        return a2 * math.cos(q2) - d4 * math.sin(q2 + q3) + a3 * math.cos(q2 + q3)
    xs = np.linspace(-PI, PI, 721)
    for x0, x1 in zip(xs[:-1], xs[1:]):
        if f(x0) * f(x1) < 0:
            for _ in range(200):
                xm = 0.5 * (x0 + x1)
                if f(x0) * f(xm) <= 0:
                    x1 = xm
                else:
                    x0 = xm
            return 0.5 * (x0 + x1)
    raise AssertionError('no root')


# -------------------------------------------------------------------------------------- IK

def _round_trip(name, mode, count, seed):
    r = load_robot(name)
    rng = np.random.default_rng(seed)
    ok = 0
    lo, hi = r.limits.position.T
    for k in range(count):
        q = rng.uniform(lo, hi)
        T = r.fk(q)
        if mode == 'pose':
            target = T
        elif mode == 'position':
            target = T[:3, 3]
        else:
            target = r.task_pose(q)
        res = r.ik(target, mode=mode, rng=k)
        assert np.all(res.q >= lo) and np.all(res.q <= hi)
        if res.success:
            assert res.residual <= 1e-6
            T2 = r.fk(res.q)
            assert np.linalg.norm(T2[:3, 3] - T[:3, 3]) <= 1e-6
            if mode == 'pose':
                assert np.linalg.norm(rotation_vector(T[:3, :3] @ T2[:3, :3].T)) <= 1e-6
            if mode == 'planar':
                assert abs(math.remainder(r.task_pose(res.q)[2] - target[2], 2 * PI)) <= 1e-6
        ok += res.success
    return ok / count


@pytest.mark.parametrize('name, mode', [
    ('lab_3dof', 'planar'), ('lab_3dof', 'position'), ('lab_3dof', 'pose'),
    ('puma560', 'pose'), ('puma560', 'position'), ('ur5e', 'pose'), ('ur5e', 'position')])
def test_ik_round_trip_success_rate(name, mode):
    rate = _round_trip(name, mode, 40, seed=hash((name, mode)) % 1000)
    print(f'IK round trip {name} {mode}: {rate:.3f}')
    assert rate >= 0.95


def test_ik_from_nearby_seed_is_quick():
    r = load_robot('puma560')
    q = np.array([0.3, 0.8, -0.5, 0.4, 0.9, -0.2])
    res = r.ik(r.fk(q), q0=q + 0.05)
    assert res.success and res.seeds == 1 and res.iterations < 20
    np.testing.assert_allclose(res.q, q, atol=1e-5)


@pytest.mark.parametrize('name, target, mode, gap', [
    ('lab_3dof', [2.0, 0.0, 0.0], 'position', 2.0 - 1.1),      # beyond reach L1+L2+L3
    ('lab_3dof', [0.5, 0.2, 0.3], 'position', 0.3),            # off the plane
    ('lab_3dof', [2.0, 0.0, 0.5], 'planar', 2.0 - 1.1),
    ('puma560', [3.0, 0.0, 0.0], 'position', 1.0),
])
def test_ik_unreachable_fails_with_residual(name, target, mode, gap):
    r = load_robot(name)
    res = r.ik(target, mode=mode, seeds=5)
    assert not res.success
    assert res.residual >= gap - 1e-9
    assert 'no solution' in res.message and res.seeds == 5


def test_ik_unreachable_orientation_for_planar_arm():
    r = load_robot('lab_3dof')
    T = r.fk((0.2, 0.5, 0.3))
    T[:3, :3] = Rotation.from_euler('x', 0.4).as_matrix() @ T[:3, :3]  # tilt out of plane
    res = r.ik(T, seeds=3)
    assert not res.success and res.orientation_error >= 0.4 - 1e-6
    assert res.position_error < 1e-6       # the position part is still met


def test_ik_respects_limits_and_reports_honestly():
    r = load_robot('puma560')
    q = np.array([0.1, 0.5, -0.5, 0.2, 0.6, 0.1])
    res = r.ik(r.fk(q), q0=np.zeros(6), max_iter=1, seeds=1)
    # max_iter bounds each of the seed's two passes (the descent, then the plain damped one)
    assert not res.success and res.residual > 1e-6 and res.iterations == 2
    lo, hi = r.limits.position.T
    # a target only reachable with joint 5 beyond its +-100 deg limit
    q_out = np.array([0.0, 0.5, -0.5, 0.0, 2.5, 0.0])
    res = r.ik(r.fk(q_out), seeds=3)
    assert np.all(res.q >= lo) and np.all(res.q <= hi)
    with pytest.raises(KinematicsError):
        r.ik(np.full((4, 4), np.nan))
    with pytest.raises(KinematicsError):
        r.ik(np.diag([1.0, 1.0, 2.0, 1.0]))
    with pytest.raises(KinematicsError, match='mode'):
        r.ik([0, 0, 0], mode='joint')


# ----------------------------------------------------------------------------- bad input

def test_bad_q_rejected():
    r = load_robot('lab_3dof')
    with pytest.raises(KinematicsError, match='expected 3 joint values'):
        r.fk([1.0, 2.0])
    with pytest.raises(KinematicsError, match='joint2'):
        r.fk([1.0, float('nan'), 2.0])
    with pytest.raises(KinematicsError, match='not finite'):
        r.jacobian(np.array([1.0, np.inf, 0.0]))
    with pytest.raises(KinematicsError, match=r'\(N, 3\)'):
        r.fk_batch(np.zeros((4, 2)))
    with pytest.raises(KinematicsError, match='rows'):
        r.fk_batch(np.array([[0, 0, 0], [0, np.nan, 0]]))


@pytest.mark.parametrize('data, message', [
    ({'convention': 'modified', 'joints': [{'alpha': 0, 'a': 0, 'd': 0}, {'alpha': 0, 'd': 0}]},
     r"joints\[1\]: missing field 'a'"),
    ({'convention': 'craig', 'joints': [{'alpha': 0, 'a': 0, 'd': 0}]}, 'convention'),
    ({'convention': 'standard', 'joints': []}, 'joints'),
    ({'convention': 'standard', 'joints': [{'alpha': 0, 'a': 'x', 'd': 0}]}, r'joints\[0\]\.a'),
    ({'convention': 'standard', 'joints': [{'alpha': 0, 'a': 0, 'd': 0, 'lenght': 1}]},
     'unknown field'),
    ({'convention': 'standard', 'joints': [
        {'alpha': 0, 'a': 0, 'd': 0, 'limits': {'position': [1, -1]}}]}, 'lower < upper'),
    ({'convention': 'standard', 'joints': [
        {'alpha': 0, 'a': 0, 'd': 0, 'limits': {'velocity': -1}}]}, 'velocity'),
    ([1, 2], 'mapping'),
])
def test_bad_robot_dicts(data, message):
    with pytest.raises(KinematicsError, match=message):
        robot_from_dict(data, where='bad.yaml')


def _urdf(joints, links='a b c'):
    ls = ''.join(f'<link name="{n}"/>' for n in links.split())
    return f'<robot name="t">{ls}{joints}</robot>'


def _j(name, parent, child, jtype='revolute', extra='<limit lower="-1" upper="1" velocity="1"/>'):
    return (f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/>'
            f'<child link="{child}"/>{extra}</joint>')


@pytest.mark.parametrize('text, kwargs, message', [
    (_urdf(_j('j1', 'a', 'b') + _j('j2', 'b', 'c') + _j('j3', 'c', 'b')), {}, 'two parent'),
    (_urdf(_j('j1', 'a', 'b') + _j('j2', 'b', 'a')), {'base_link': 'a', 'tip_link': 'b'},
     'two parent|loop'),
    (_urdf(_j('j1', 'b', 'c') + _j('j2', 'c', 'b'), links='b c'), {'tip_link': 'c'},
     'loop|root'),
    (_urdf(_j('j1', 'a', 'b') + _j('j2', 'b', 'c')), {'tip_link': 'hand'}, "'hand' not found"),
    (_urdf(_j('j1', 'a', 'b') + _j('j2', 'a', 'c')), {}, 'leaves'),
    (_urdf(_j('j1', 'a', 'b') + _j('j2', 'b', 'c', 'floating', '')), {}, 'not supported'),
    (_urdf(_j('j1', 'a', 'b') + _j('j2', 'b', 'c', 'revolute', '')), {}, 'without <limit>'),
    (_urdf(_j('j1', 'a', 'b') + _j('j2', 'b', 'x')), {}, 'unknown link'),
    (_urdf(_j('j1', 'a', 'b', 'fixed', '') + _j('j2', 'b', 'c', 'fixed', '')), {},
     'no movable joint'),
    ('<robot><link name="a"/>', {}, 'not valid XML'),
    (_urdf(_j('j1', 'a', 'b', 'revolute', '<axis xyz="0 0 0"/><limit velocity="1"/>')
           + _j('j2', 'b', 'c')), {}, 'axis is zero'),
])
def test_bad_urdf(text, kwargs, message):
    with pytest.raises(KinematicsError, match=message):
        load_urdf(text, **kwargs)


def test_load_robot_files(tmp_path):
    with pytest.raises(KinematicsError, match="unknown robot 'nope'"):
        load_robot('nope')
    p = tmp_path / 'arm.yaml'
    p.write_text('name: arm\nconvention: standard\njoints:\n  - {alpha: 0, a: 1, d: 0}\n')
    r = load_robot(str(p))
    np.testing.assert_allclose(r.fk([PI / 2])[:3, 3], (0, 1, 0), atol=1e-12)
    bad = tmp_path / 'bad.yaml'
    bad.write_text('name: [unclosed\n')
    with pytest.raises(KinematicsError, match=r'bad\.yaml: malformed YAML/JSON at line 2'):
        load_robot(str(bad))
    u = tmp_path / 'odd.urdf'
    u.write_text(ODD_URDF.replace('<joint name="branch" type="fixed"><parent link="a"/>'
                                  '<child link="side"/></joint>', '').replace(
        '<link name="side"/>', ''))
    r = load_robot(str(u))
    assert r.n == 4 and r.name == 'odd'


def test_documented_example_robot_file_loads_and_matches_builtin(tmp_path):
    # the documented example robot file, verbatim: joints 2 and 3 give no limits (-> unlimited)
    p = tmp_path / 'lab.yaml'
    p.write_text("""name: lab_3dof
convention: modified        # modified (Craig: alpha_{i-1}, a_{i-1}, d_i, theta_i) | standard
joints:
  - {name: joint1, alpha: 0.0,        a: 0.0, d: 0.0, theta_offset: 0.0,
     limits: {position: [-3.1416, 3.1416], velocity: 2.0, acceleration: 4.0}}
  - {name: joint2, alpha: 3.14159265, a: 0.5, d: 0.0}
  - {name: joint3, alpha: 0.0,        a: 0.4, d: 0.0}
tool: {alpha: 0.0, a: 0.2, d: 0.0, theta: 0.0}   # fixed end-effector frame after the last joint
""")
    r = load_robot(str(p))
    assert r.limits.velocity[0] == 2.0 and np.isinf(r.limits.velocity[1])
    assert np.isinf(r.limits.position[2]).all()
    lab = load_robot('lab_3dof')
    for q in np.random.default_rng(14).uniform(-PI, PI, (10, 3)):
        np.testing.assert_allclose(r.fk(q), lab.fk(q), atol=1e-8)   # alpha rounded to 1e-8
    assert r.planar


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(['revolute', 'prismatic']),
                          st.sampled_from([0.0, PI / 2, -PI / 2, PI, 0.37, -1.2]),
                          st.sampled_from([0.0, 0.3, -0.25]),
                          st.sampled_from([0.0, 0.1, -0.4]),
                          st.sampled_from([0.0, PI / 2, 0.8])), min_size=1, max_size=7),
       st.sampled_from(['modified', 'standard']), st.integers(0, 2 ** 31))
def test_random_dh_chains_match_plain_product(links, conv, seed):
    """The generated, constant-folded code equals the textbook product for any DH chain."""
    joints = []
    for kind, alpha, a, d, th in links:
        j = {'type': kind, 'alpha': alpha, 'a': a, 'd': d}
        j['theta' if kind == 'prismatic' else 'theta_offset'] = th
        joints.append(j)
    r = Robot.from_dh(joints, convention=conv, tool={'a': 0.05, 'alpha': 0.3, 'd': 0.02})
    rng = np.random.default_rng(seed)
    Q = rng.uniform(-2, 2, (3, len(joints)))
    for q in Q:
        T = np.eye(4)
        for j, qi in zip(joints, q):
            pr = j['type'] == 'prismatic'
            th = j['theta'] if pr else qi + j['theta_offset']
            d = j['d'] + (qi if pr else 0.0)
            if conv == 'modified':
                T = T @ _rx(j['alpha']) @ _tr(j['a'], 0, 0) @ _rz(th) @ _tr(0, 0, d)
            else:
                T = T @ _rz(th) @ _tr(0, 0, d) @ _tr(j['a'], 0, 0) @ _rx(j['alpha'])
        if conv == 'modified':
            T = T @ _rx(0.3) @ _tr(0.05, 0, 0) @ _tr(0, 0, 0.02)
        else:
            T = T @ _tr(0, 0, 0.02) @ _tr(0.05, 0, 0) @ _rx(0.3)
        np.testing.assert_allclose(r.fk(q), T, atol=1e-12)
        np.testing.assert_allclose(r.jacobian(q), numeric_jacobian(r, q), atol=1e-7)
    np.testing.assert_allclose(r.fk_batch(Q)[1], r.fk(Q[1]), atol=1e-13)


def test_dh_prismatic_d_offset_is_honoured():
    # d_offset on a prismatic joint: d = q + d_offset, theta fixed (independent product)
    joints = [{'type': 'prismatic', 'alpha': PI / 3, 'a': 0.2, 'd_offset': 0.25, 'theta': 0.4},
              {'alpha': 0.0, 'a': 0.3, 'd': 0.1, 'theta_offset': -0.2}]
    for conv in ('modified', 'standard'):
        r = Robot.from_dh(joints, convention=conv)
        for q in np.random.default_rng(8).uniform(-1, 1, (5, 2)):
            if conv == 'modified':
                T = (_rx(PI / 3) @ _tr(0.2, 0, 0) @ _rz(0.4) @ _tr(0, 0, q[0] + 0.25)
                     @ _rx(0.0) @ _tr(0.3, 0, 0) @ _rz(q[1] - 0.2) @ _tr(0, 0, 0.1))
            else:
                T = (_rz(0.4) @ _tr(0, 0, q[0] + 0.25) @ _tr(0.2, 0, 0) @ _rx(PI / 3)
                     @ _rz(q[1] - 0.2) @ _tr(0, 0, 0.1) @ _tr(0.3, 0, 0))
            np.testing.assert_allclose(r.fk(q), T, atol=1e-12)


@pytest.mark.parametrize('joint, field', [
    ({'alpha': 0, 'a': 0.1, 'd': 0, 'theta': 0.3}, 'theta'),
    ({'alpha': 0, 'a': 0.1, 'd': 0, 'd_offset': 0.3}, 'd_offset'),
    ({'type': 'continuous', 'alpha': 0, 'a': 0.1, 'd': 0, 'theta': 0.3}, 'theta'),
    ({'type': 'prismatic', 'alpha': 0, 'a': 0.1, 'd': 0, 'theta_offset': 0.3}, 'theta_offset'),
    ({'type': 'prismatic', 'alpha': 0, 'a': 0.1, 'd': 0, 'd_offset': 0.3}, 'd_offset'),
    ({'alpha': 0, 'a': 0.1, 'd': 0, 'colour': 'red'}, 'colour'),
])
def test_dh_fields_that_do_not_apply_are_refused_with_their_path(joint, field):
    joints = [{'alpha': 0.0, 'a': 0.5, 'd': 0.0}, joint]
    with pytest.raises(KinematicsError, match=rf'^arm\.joints\[1\]\.{field}: '):
        Robot.from_dh(joints, name='arm')


def test_ik_q0_outside_limits_is_reported_not_clipped():
    r = load_robot('lab_3dof')
    lo, hi = r.limits.position[0]
    target = [0.6, 0.2, 0.3]
    with pytest.raises(KinematicsError, match=r'q0\[0\] \(joint1\) = 10 is outside its position'):
        r.ik(target, mode='planar', q0=[10.0, 0.0, 0.0])
    # at the limit (and within rounding of it) is fine
    res = r.ik(target, mode='planar', q0=[hi, 0.0, 0.0])
    assert res.success
    r.ik(target, mode='planar', q0=[lo - 1e-15, 0.0, 0.0])


def test_ik_pose_target_bottom_row_validated():
    r = load_robot('puma560')
    T = r.fk(np.array([0.1, -0.3, 0.2, 0.4, 0.5, -0.6]))
    for bad_row in ([0, 0, 0, 2.0], [0.1, 0, 0, 1.0]):
        Tb = T.copy()
        Tb[3] = bad_row
        with pytest.raises(KinematicsError, match=r'bottom row must be \[0, 0, 0, 1\]'):
            r.ik(Tb)
    assert r.ik(T).success
