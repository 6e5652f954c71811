"""`trajectory-planner fk` as a user runs it: a subprocess, JSON/text output, one-line errors."""
import json
import math
import pathlib
import subprocess
import sys

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
L1, L2, L3 = 0.5, 0.4, 0.2


def fk(*args):
    return subprocess.run([sys.executable, '-m', 'trajectory_planner.cli', 'fk', *args],
                          capture_output=True, text=True, cwd=ROOT, timeout=60)


def test_json_lab_arm_hand_values():
    r = fk('--robot', 'lab_3dof', '--q', '-pi/2,pi/2,0.1', '--format', 'json')
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    for key in ('pose', 'position', 'quaternion', 'jacobian', 'manipulability', 'singular',
                'condition_number'):
        assert key in d
    q1, q2, q3 = -math.pi / 2, math.pi / 2, 0.1
    a2, a3 = q1 - q2, q1 - q2 - q3
    x = L1 * math.cos(q1) + L2 * math.cos(a2) + L3 * math.cos(a3)
    y = L1 * math.sin(q1) + L2 * math.sin(a2) + L3 * math.sin(a3)
    np.testing.assert_allclose(d['position'], (x, y, 0), atol=1e-12)
    T = np.array(d['pose'])
    assert T.shape == (4, 4)
    np.testing.assert_allclose(T[:3, 3], d['position'])
    # quaternion of Rz(a3) Rx(pi): (cos(a3/2), sin(a3/2), 0, 0) as (x, y, z, w), up to sign
    qx, qy, qz, qw = d['quaternion']
    expect = np.array([math.cos(a3 / 2), math.sin(a3 / 2), 0, 0])
    assert abs(abs(np.dot([qx, qy, qz, qw], expect)) - 1) < 1e-12
    J = np.array(d['jacobian'])
    assert J.shape == (6, 3)
    np.testing.assert_allclose(J[5], (1, -1, -1), atol=1e-12)
    assert d['manipulability'] == pytest.approx(L1 * L2 * abs(math.sin(q2)), rel=1e-12)
    assert d['singular'] is False
    np.testing.assert_allclose(d['task'][:2], (x, y), atol=1e-12)


def test_json_singular_and_negative_first_value():
    r = fk('--robot', 'lab_3dof', '--q', '-1,0,0.3', '--format', 'json')
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d['singular'] is True and d['manipulability'] < 1e-12
    assert d['q'] == [-1.0, 0.0, 0.3]


def test_q_uses_the_spec_number_grammar():
    r = fk('--robot', 'lab_3dof', '--q', '-2*pi/3,pi*pi/8,2pi', '--format', 'json')
    assert r.returncode == 0, r.stderr
    np.testing.assert_allclose(json.loads(r.stdout)['q'],
                               [-2 * math.pi / 3, math.pi ** 2 / 8, 2 * math.pi], rtol=1e-15)
    line = _err(fk('--robot', 'lab_3dof', '--q', '0,pi/0,1'))
    assert line.startswith('trajectory-planner fk: error: --q: value 2') and 'pi/0' in line


def test_text_output_puma_and_urdf():
    r = fk('--robot', 'puma560', '--q', '0,0,0,0,0.5,0')
    assert r.returncode == 0, r.stderr
    assert 'manipulability' in r.stdout and 'singular no' in r.stdout
    assert '0.452100' in r.stdout        # x = a2 + a3 at q1..q4 = 0
    r = fk('--robot', str(ROOT / 'trajectory_planner' / 'robots' / 'ur5e.urdf'),
           '--q=0,0,0,0,0,0', '--format', 'json')
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    # UR5e at zero: x = a2 + a3, y = -(d4 + d6), z = d1 - d5
    np.testing.assert_allclose(d['position'], (-0.425 - 0.3922, -0.1333 - 0.0996,
                                               0.1625 - 0.0997), atol=1e-12)


def _err(r):
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    return lines[0]


def test_bad_q_and_robot():
    line = _err(fk('--robot', 'lab_3dof', '--q', '1,2'))
    assert line.startswith('trajectory-planner fk: error:') and 'expected 3 joint values' in line
    assert 'value 2' in _err(fk('--robot', 'lab_3dof', '--q', '1,nan,2'))
    assert 'value 1' in _err(fk('--robot', 'lab_3dof', '--q', 'abc,1,2'))
    assert "unknown robot 'marvin'" in _err(fk('--robot', 'marvin', '--q', '1'))


def test_argparse_errors_exit_2():
    r = fk('--robot', 'lab_3dof')
    assert r.returncode == 2 and '--q' in r.stderr


@pytest.mark.parametrize('name, text, message', [
    ('broken.yaml', 'name: x\njoints: [\n', 'broken.yaml: malformed YAML/JSON at line 3'),
    ('missing.yaml', 'convention: modified\njoints:\n  - {alpha: 0, a: 0}\n',
     "joints[0]: missing field 'd'"),
    ('loop.urdf', '<robot name="l"><link name="a"/><link name="b"/><link name="c"/>'
     '<joint name="j1" type="continuous"><parent link="a"/><child link="b"/></joint>'
     '<joint name="j2" type="continuous"><parent link="b"/><child link="c"/></joint>'
     '<joint name="j3" type="continuous"><parent link="c"/><child link="b"/></joint></robot>',
     'two parent joints'),
    ('notip.yaml', 'urdf: tree.urdf\ntip_link: hand\n', "tip link 'hand' not found"),
    ('tree.urdf', '<robot name="t"><link name="a"/><link name="b"/><link name="c"/>'
     '<joint name="j1" type="continuous"><parent link="a"/><child link="b"/></joint>'
     '<joint name="j2" type="continuous"><parent link="a"/><child link="c"/></joint></robot>',
     'give tip_link'),
])
def test_bad_robot_files(tmp_path, name, text, message):
    (tmp_path / 'tree.urdf').write_text(
        '<robot name="t"><link name="a"/><link name="b"/>'
        '<joint name="j1" type="continuous"><parent link="a"/><child link="b"/></joint></robot>')
    p = tmp_path / name
    p.write_text(text)
    line = _err(fk('--robot', str(p), '--q', '0'))
    assert message in line


def test_urdf_tip_option(tmp_path):
    p = tmp_path / 'two.urdf'
    p.write_text('<robot name="t"><link name="a"/><link name="b"/><link name="c"/>'
                 '<joint name="j1" type="continuous"><parent link="a"/><child link="b"/>'
                 '<origin xyz="1 0 0"/><axis xyz="0 0 1"/></joint>'
                 '<joint name="j2" type="fixed"><parent link="a"/><child link="c"/></joint>'
                 '</robot>')
    assert 'give tip_link' in _err(fk('--robot', str(p), '--q', '0'))
    r = fk('--robot', str(p), '--tip', 'b', '--q', '0.5', '--format', 'json')
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    np.testing.assert_allclose(d['position'], (1, 0, 0), atol=1e-12)
    np.testing.assert_allclose(d['quaternion'], (0, 0, math.sin(0.25), math.cos(0.25)),
                               atol=1e-12)
    assert 'URDF files only' in _err(fk('--robot', 'lab_3dof', '--tip', 'x', '--q', '0,0,0'))
