"""Standing cross-check of the URDF loader and the kinematics against Pinocchio, over every URDF
of example-robot-data.

Every file either loads or is refused with a reason that is checked against the file itself
(read here with ElementTree, independently of the loader). Every chain from the root link to a
leaf link with a movable joint is loaded and its FK and geometric Jacobian are compared with
Pinocchio's at 100 random configurations to 1e-12. Pinocchio's model is built without mimic
support, so the mimic relations (q = multiplier q_source + offset) are applied here from the
URDF: a mimic joint's value from its source, and the source's Jacobian column collecting the
mimic joint's column times the multiplier.
"""

import ast
import glob
import importlib.metadata
import math
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from trajectory_planner.errors import KinematicsError
from trajectory_planner.kinematics import load_urdf

pin = pytest.importorskip('pinocchio')

CONFIGS = 100
TOL = 1e-12


def _robots_dir():
    try:
        dist = importlib.metadata.distribution('example-robot-data')
    except importlib.metadata.PackageNotFoundError:
        pytest.skip('example-robot-data is not installed')
    return str(dist.locate_file('cmeel.prefix/share/example-robot-data/robots'))


def _urdfs():
    return sorted(glob.glob(_robots_dir() + '/**/*.urdf', recursive=True))


class Tree:
    """A URDF as the file says it: links, joints by child link, roots, leaves, mimic relations."""

    def __init__(self, path):
        root = ET.parse(path).getroot()
        self.links = [el.get('name') for el in root.findall('link')]
        self.joint_of = {el.find('child').get('link'): el for el in root.findall('joint')}
        self.parent = {c: el.find('parent').get('link') for c, el in self.joint_of.items()}
        self.roots = [lk for lk in self.links if lk not in self.parent]
        has_child = set(self.parent.values())
        self.leaves = [lk for lk in self.links if lk not in has_child]
        self.mimic = {}
        for el in root.findall('joint'):
            m = el.find('mimic')
            if m is not None:
                self.mimic[el.get('name')] = (m.get('joint'), float(m.get('multiplier', 1.0)),
                                              float(m.get('offset', 0.0)))

    def path(self, tip):
        """Joint elements from the root down to ``tip``."""
        out, link = [], tip
        while link in self.parent:
            out.append(self.joint_of[link])
            link = self.parent[link]
        return out[::-1]


def _chains():
    """(path, tree, root, leaf) of every root-to-leaf chain with a movable joint."""
    out = []
    for path in _urdfs():
        tree = Tree(path)
        if len(tree.roots) != 1:
            continue
        for leaf in tree.leaves:
            if any(el.get('type') != 'fixed' for el in tree.path(leaf)):
                out.append((path, tree, tree.roots[0], leaf))
    return out


@pytest.fixture(scope='module')
def chains():
    """Every chain loaded once: (path, tree, leaf, Robot or the KinematicsError)."""
    loaded = []
    for path, tree, root, leaf in _chains():
        try:
            loaded.append((path, tree, leaf, load_urdf(path, root, leaf)))
        except KinematicsError as exc:
            loaded.append((path, tree, leaf, exc))
    return loaded


def test_every_urdf_loads_or_is_refused_for_a_true_reason():
    paths = _urdfs()
    assert len(paths) >= 69
    reasons = {}
    for path in paths:
        tree = Tree(path)
        try:
            r = load_urdf(path)
        except KinematicsError as exc:
            msg = str(exc)
            m = re.search(r'tree has leaves (\[.*?\]); give tip_link', msg)
            if m:
                assert sorted(ast.literal_eval(m.group(1))) == sorted(tree.leaves)
                assert len(tree.leaves) > 1
                reason = 'several leaves'
            elif 'has no <link> elements' in msg:
                assert tree.links == []
                reason = 'no links'
            elif 'the chain has no movable joint' in msg:
                assert len(tree.leaves) == 1
                assert all(el.get('type') == 'fixed' for el in tree.path(tree.leaves[0]))
                reason = 'no movable joint'
            else:
                pytest.fail(f'{path}: refused for a reason this check does not know: {msg}')
            reasons[reason] = reasons.get(reason, 0) + 1
            continue
        # loaded: the file has one root and one leaf, the DOF are its independent joints
        assert len(tree.roots) == 1 and len(tree.leaves) == 1
        movable = [el.get('name') for el in tree.path(tree.leaves[0])
                   if el.get('type') != 'fixed' and el.get('name') not in tree.mimic]
        assert r.joint_names == movable
        reasons['loads'] = reasons.get('loads', 0) + 1
    assert reasons.get('loads', 0) >= 10 and reasons.get('several leaves', 0) >= 50


def test_every_chain_loads_or_is_refused_for_a_true_reason(chains):
    assert len(chains) >= 500
    refused, placeholders = {}, 0
    for path, tree, leaf, r in chains:
        joints = tree.path(leaf)
        if isinstance(r, KinematicsError):
            m = re.search(r'<mimic joint="([^"]+)">: no such joint', str(r))
            if m:                          # the file's mimic names a joint it does not have
                assert m.group(1) not in {e.get('name') for e in tree.joint_of.values()}
                refused['mimic of a missing joint'] = refused.get('mimic of a missing joint',
                                                                  0) + 1
                continue
            m = re.search(r"joint '([^']+)': joint type '(\w+)' not supported", str(r))
            assert m, f'{path} -> {leaf}: {r}'
            refused['joint type'] = refused.get('joint type', 0) + 1
            el = next(e for e in joints if e.get('name') == m.group(1))
            assert el.get('type') == m.group(2) and m.group(2) not in (
                'revolute', 'continuous', 'prismatic', 'fixed')
            continue
        chain = [e.get('name') for e in joints if e.get('type') != 'fixed']
        assert r.chain_joint_names == chain
        independent = [j for j in chain if j not in tree.mimic]
        sources = [tree.mimic[j][0] for j in chain if j in tree.mimic]
        assert set(r.joint_names) == set(independent) | set(sources)
        # limits as robot_state_publisher reads them: lower = upper and velocity = 0 (or
        # absent) are placeholders for "no limit given"
        by_name = {e.get('name'): e for e in tree.joint_of.values()}
        for name, (lo, hi), vel in zip(r.joint_names, r.limits.position, r.limits.velocity):
            el = by_name[name]
            lim = el.find('limit')
            attr = {} if lim is None else lim.attrib
            lower, upper = float(attr.get('lower', 0)), float(attr.get('upper', 0))
            if el.get('type') == 'continuous' or lower == upper:
                lower, upper = -math.inf, math.inf
            assert (lo, hi) == (lower, upper), f'{path}: {name}'
            assert vel == (float(attr.get('velocity', 0)) or math.inf), f'{path}: {name}'
            placeholders += int(lower == -math.inf and el.get('type') != 'continuous')
    assert placeholders > 0                 # the corpus has them (double pendulums, romeo...)


def _pin_q(model, names, q):
    qp = pin.neutral(model)
    for name, value in zip(names, q):
        jm = model.joints[model.getJointId(name)]
        if jm.nq == 2:                                   # continuous: (cos, sin)
            qp[jm.idx_q], qp[jm.idx_q + 1] = np.cos(value), np.sin(value)
        else:
            qp[jm.idx_q] = value
    return qp


def test_fk_and_jacobian_equal_pinocchio(chains):
    rng = np.random.default_rng(14)
    models = {}
    compared, worst = 0, 0.0
    for path, tree, leaf, r in chains:
        if isinstance(r, KinematicsError):
            continue
        if path not in models:
            model = pin.buildModelFromUrdf(path)
            models[path] = (model, model.createData())
        model, data = models[path]
        fid = model.getFrameId(leaf, pin.FrameType.BODY)
        chain = r.chain_joint_names
        index = {n: i for i, n in enumerate(r.joint_names)}
        # chain joint c = mult q[src] + off (mimic) or q[c]; the Jacobian's column map
        coef = np.zeros((len(chain), r.n))
        off = np.zeros(len(chain))
        for c, name in enumerate(chain):
            src, mult, o = tree.mimic.get(name, (name, 1.0, 0.0))
            coef[c, index[src]] = mult
            off[c] = o
        vcols = [model.joints[model.getJointId(n)].idx_v for n in chain]
        Q = rng.uniform(-np.pi, np.pi, (CONFIGS, r.n))
        T, J = r.fk_jacobian_batch(Q)
        for k in range(CONFIGS):
            qc = coef @ Q[k] + off
            qp = _pin_q(model, chain, qc)
            pin.framesForwardKinematics(model, data, qp)
            Jp = pin.computeFrameJacobian(model, data, qp, fid, pin.LOCAL_WORLD_ALIGNED)
            J_ref = Jp[:, vcols] @ coef
            worst = max(worst, np.abs(data.oMf[fid].homogeneous - T[k]).max(),
                        np.abs(J_ref - J[k]).max())
        compared += 1
    assert compared >= 500
    assert worst <= TOL, f'{compared} chains: worst FK/Jacobian difference {worst:.3g}'


def test_ik_solves_reachable_tiago_arm_poses():
    # issue 14 item 7 (the reported pose is not known): reachable poses of TIAGo's 7-DOF arm,
    # from configurations within its limits, must be found with the default seeds; the
    # solution's FK is checked against the target here
    path = next(p for p in _urdfs() if p.endswith('tiago_description/robots/tiago.urdf'))
    r = load_urdf(path, 'torso_lift_link', 'arm_tool_link')
    assert r.n == 7
    lo, hi = r.limits.position[:, 0], r.limits.position[:, 1]
    rng = np.random.default_rng(9)
    for _ in range(100):
        target = r.fk(rng.uniform(lo, hi))
        res = r.ik(target)
        assert res.success, res.message
        T = r.fk(res.q)
        assert np.abs(T[:3, 3] - target[:3, 3]).max() <= 1e-6
        assert np.abs(T[:3, :3] - target[:3, :3]).max() <= 1e-6
        assert np.all((res.q >= lo) & (res.q <= hi))


def _plain_damped_ik(robot, target, q, lo, hi, iters=200, lam=1e-2, tol=1e-6):
    """The reference: a plain damped least-squares IK (fixed damping, every step taken and
    clipped to the limits), as the outside check ran it."""
    for _ in range(iters):
        T, J = robot.fk_jacobian(q.tolist())
        dR = target[:3, :3] @ T[:3, :3].T
        angle = math.acos(max(-1.0, min(1.0, (np.trace(dR) - 1) / 2)))
        axis = np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0], dR[1, 0] - dR[0, 1]])
        w = axis * (angle / (2 * math.sin(angle))) if angle > 1e-9 else axis / 2
        e = np.concatenate([target[:3, 3] - T[:3, 3], w])
        if np.linalg.norm(e) <= tol:
            return True
        q = np.clip(q + np.linalg.solve(J.T @ J + lam * np.eye(robot.n), J.T @ e), lo, hi)
    return False


def test_ik_finds_whatever_a_plain_damped_solver_finds_from_the_same_seed():
    # issue 14 item 7: a plain damped solver found a TIAGo pose our IK gave up on. From one
    # seed each, on poses near and far from the limits, ours must solve every pose it solves
    path = next(p for p in _urdfs() if p.endswith('tiago_description/robots/tiago.urdf'))
    r = load_urdf(path, 'torso_lift_link', 'arm_tool_link')
    lo, hi = r.limits.position[:, 0], r.limits.position[:, 1]
    rng = np.random.default_rng(11)
    missed, plain_count, ours_count = [], 0, 0
    for i in range(60):
        target = r.fk(rng.uniform(lo, hi))
        seed = rng.uniform(lo, hi)
        ours = r.ik(target, q0=seed, seeds=1).success
        plain = _plain_damped_ik(r, target, seed.copy(), lo, hi)
        plain_count += plain
        ours_count += ours
        if plain and not ours:
            missed.append(i)
    assert not missed, f'poses {missed}: the plain damped solver converged, ours did not'
    assert plain_count >= 20 and ours_count >= plain_count
