"""Denavit-Hartenberg tables (modified/Craig and standard) to chain elements, and the joint
field checks shared with the URDF reader.

A chain is a list of ``('fixed', T4x4)``, ``('joint', name, type, axis, (lower, upper), velocity,
acceleration)`` and ``('frame',)`` elements (see :class:`~.robot.Robot`).
"""

import math

from ..errors import KinematicsError
from ..inputs import shorten
from .rotations import dh_modified, dh_standard, rot_z, xyz_rpy

__all__ = ['dh_elements', 'joint_limits', 'joint_jerk', 'jerk_limits']


def _num(d, key, where, default=None):
    if key not in d:
        if default is None:
            raise KinematicsError(f'{where}: missing field {shorten(key)}')
        return default
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise KinematicsError(f'{where}.{key}: expected a finite number, got {shorten(v)}')
    return float(v)


def joint_limits(d, where, jtype):
    """``[(lower, upper), velocity, acceleration]`` of a joint from its ``limits`` mapping
    (``position``, ``velocity``, ``acceleration``; ``inf`` when not given, continuous joints
    unlimited in position; ``jerk`` is read by :func:`joint_jerk`); errors name the field as
    ``{where}.limits.field``."""
    lim = d.get('limits', {}) or {}
    if not isinstance(lim, dict):
        raise KinematicsError(f'{where}.limits: expected a mapping')
    unknown = set(lim) - {'position', 'velocity', 'acceleration', 'jerk'}
    if unknown:
        raise KinematicsError(f'{where}.limits: unknown field(s) {sorted(unknown)}')
    pos = lim.get('position', [-math.inf, math.inf])
    if jtype == 'continuous':
        pos = [-math.inf, math.inf]
    try:
        lo, hi = (float(x) for x in pos)
    except (TypeError, ValueError):
        raise KinematicsError(f'{where}.limits.position: expected [lower, upper], '
                              f'got {shorten(pos)}') from None
    if math.isnan(lo) or math.isnan(hi) or not lo < hi:
        raise KinematicsError(f'{where}.limits.position: need lower < upper, got {shorten(pos)}')
    out = [(lo, hi)]
    for key in ('velocity', 'acceleration'):
        v = lim.get(key, math.inf)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
            raise KinematicsError(f'{where}.limits.{key}: expected a positive number, '
                                  f'got {shorten(v)}')
        out.append(float(v))
    return out


def joint_jerk(d, where):
    """A joint's jerk limit (units/s^3) from its ``limits.jerk``, or None when not given."""
    lim = d.get('limits', {}) or {}
    if not isinstance(lim, dict) or lim.get('jerk') is None:
        return None
    v = lim['jerk']
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not (0 < v < math.inf):
        raise KinematicsError(f'{where}.limits.jerk: expected a positive finite number, '
                              f'got {shorten(v)}')
    return float(v)


def jerk_limits(joints, where):
    """Per-joint jerk limits of a list of joint mappings: a list of floats, or None when no
    joint gives one. Jerk limits are all or nothing (a jerk-limited plan needs one per joint):
    a joint without one beside joints with one is refused, naming it."""
    jerks = [joint_jerk(j, f'{where}.joints[{i}]') if isinstance(j, dict) else None
             for i, j in enumerate(joints)]
    given = [v is not None for v in jerks]
    if not any(given):
        return None
    if not all(given):
        i, k = given.index(False), given.index(True)
        raise KinematicsError(f'{where}.joints[{i}].limits.jerk: missing; joints[{k}] has a '
                              f'jerk limit, so every joint needs one (or give none: no jerk '
                              f'limit)')
    return jerks


_DH_COMMON_KEYS = {'name', 'type', 'alpha', 'a', 'limits'}
#: DH fields accepted per joint type. Revolute (and continuous): theta = q + theta_offset, d fixed.
#: Prismatic: d = q + d_offset (``d`` is accepted as the same offset, not both), theta fixed.
_DH_KEYS = {
    'revolute': _DH_COMMON_KEYS | {'d', 'theta_offset'},
    'continuous': _DH_COMMON_KEYS | {'d', 'theta_offset'},
    'prismatic': _DH_COMMON_KEYS | {'d', 'd_offset', 'theta'},
}
_DH_WRONG_KEY = {
    'theta': "a revolute joint's theta is its variable q; give a constant offset as theta_offset",
    'd_offset': "a revolute joint's d is fixed: give it as d",
    'theta_offset': "a prismatic joint's theta is fixed: give it as theta",
}


def dh_elements(data, where='robot'):
    """Chain elements of a DH robot mapping ``{convention, joints, tool, base}``.

    ``convention``: ``modified`` (Craig: ``alpha_{i-1}, a_{i-1}, d_i, theta_i``) or ``standard``
    (``theta_i, d_i, a_i, alpha_i``). Joints: ``{name, type: revolute|continuous|prismatic
    (default revolute), alpha, a, limits}`` plus, for revolute joints, ``d`` (fixed) and
    ``theta_offset`` (theta = q + theta_offset, default 0), for prismatic joints ``theta``
    (fixed, default 0) and ``d_offset`` (d = q + d_offset; ``d`` is accepted with the same
    meaning, not both). A field that does not apply to the joint's type (``theta`` on a revolute
    joint, ``theta_offset`` on a prismatic one, ...) is refused with its path
    ``joints[i].field``. ``tool: {alpha, a, d, theta}`` is the fixed frame after the last joint
    (same convention), ``base: {xyz, rpy}`` an optional base transform.
    """
    conv = data.get('convention')
    if conv not in ('modified', 'standard'):
        raise KinematicsError(f"{where}.convention: expected 'modified' or 'standard', "
                              f'got {shorten(conv)}')
    joints = data.get('joints')
    if not isinstance(joints, list) or not joints:
        raise KinematicsError(f'{where}.joints: expected a non-empty list of joints')
    elements = []
    base = data.get('base')
    if base:
        elements.append(('fixed', xyz_rpy(base.get('xyz', [0, 0, 0]),
                                          base.get('rpy', [0, 0, 0]))))
    for i, j in enumerate(joints):
        w = f'{where}.joints[{i}]'
        if not isinstance(j, dict):
            raise KinematicsError(f'{w}: expected a mapping with alpha, a, d')
        jtype = j.get('type', 'revolute')
        if jtype not in _DH_KEYS:
            raise KinematicsError(f'{w}.type: expected revolute, continuous or prismatic, got '
                                  f'{shorten(jtype)}')
        for key in j:
            if key in _DH_KEYS[jtype]:
                continue
            why = _DH_WRONG_KEY.get(key) if key in set().union(*_DH_KEYS.values()) else None
            raise KinematicsError(f'{w}.{key}: ' + (why or f'unknown field (a {jtype} joint has '
                                                          f'{", ".join(sorted(_DH_KEYS[jtype]))})'))
        if jtype == 'prismatic' and 'd' in j and 'd_offset' in j:
            raise KinematicsError(f'{w}.d_offset: give the prismatic offset (d = q + offset) as d '
                                  f'or as d_offset, not both')
        dkey = 'd_offset' if jtype == 'prismatic' and 'd_offset' in j else 'd'
        alpha, a, d = _num(j, 'alpha', w), _num(j, 'a', w), _num(j, dkey, w)
        jname = str(j.get('name', f'joint{i + 1}'))
        lims = joint_limits(j, w, jtype)
        if jtype == 'prismatic':
            theta = _num(j, 'theta', w, 0.0)
            jel = ('joint', jname, 'prismatic', (0, 0, 1), *lims)
            if conv == 'modified':
                elements += [('fixed', dh_modified(alpha, a, theta, d)), jel, ('frame',)]
            else:
                elements += [('fixed', dh_standard(theta, d, 0.0, 0.0)), jel,
                             ('fixed', dh_standard(0.0, 0.0, a, alpha)), ('frame',)]
        else:
            th0 = _num(j, 'theta_offset', w, 0.0)
            jel = ('joint', jname, jtype, (0, 0, 1), *lims)
            if conv == 'modified':
                elements += [('fixed', dh_modified(alpha, a, th0, d)), jel, ('frame',)]
            else:
                elements += [('fixed', rot_z(th0)), jel,
                             ('fixed', dh_standard(0.0, d, a, alpha)), ('frame',)]
    tool = data.get('tool') or {}
    if not isinstance(tool, dict):
        raise KinematicsError(f'{where}.tool: expected a mapping with alpha, a, d, theta')
    w = f'{where}.tool'
    ta, tA, td, tt = (_num(tool, k, w, 0.0) for k in ('alpha', 'a', 'd', 'theta'))
    if conv == 'modified':
        elements.append(('fixed', dh_modified(ta, tA, tt, td)))
    else:
        elements.append(('fixed', dh_standard(tt, td, tA, ta)))
    return elements
