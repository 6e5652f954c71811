"""Robots from files and names: robot YAML (a DH table or a URDF reference), URDF, and the
builtin robots in ``trajectory_planner/robots``.
"""

import dataclasses
import os

from ..errors import KinematicsError, SpecError
from ..inputs import load_document, read_text, shorten
from ..limits import vector
from .dh import dh_elements, jerk_limits
from .robot import Robot

__all__ = ['ROBOTS_DIR', 'robot_from_dict', 'load_urdf', 'builtin_robots', 'load_robot']

ROBOTS_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'robots')


def robot_from_dict(data, where='robot', base_dir=None):
    """Robot from a parsed robot file: a DH table or a URDF reference.

    DH files: ``{name, convention: modified|standard, joints: [...], tool, base}``, see
    :func:`~.dh.dh_elements` for the joint fields. URDF-backed files: ``{name, urdf: path,
    base_link, tip_link, limits: {acceleration: [..], velocity: [..], jerk: [..]}}`` (lists
    override the URDF's values per joint, one value per joint; a relative path is taken from
    ``base_dir``). Jerk limits (``limits.jerk`` per DH joint, or the URDF file's list) are given
    for every joint or for none; none means no jerk limit (``robot.limits.jerk`` is None).
    """
    if not isinstance(data, dict):
        raise KinematicsError(f'{where}: robot file must be a mapping, got {type(data).__name__}')
    name = data.get('name', 'robot')
    if not isinstance(name, str) or not name:
        raise KinematicsError(f'{where}.name: expected a text, got {shorten(name)}')
    if 'urdf' in data:
        path = data['urdf']
        for key in ('urdf', 'base_link', 'tip_link'):
            v = data.get(key)
            if not (isinstance(v, str) and v) and (key == 'urdf' or v is not None):
                raise KinematicsError(f'{where}.{key}: expected a text, got {shorten(v)}')
        if not isinstance(data.get('limits') or {}, dict):
            raise KinematicsError(f'{where}.limits: expected a mapping, got '
                                  f'{shorten(data["limits"])}')
        if base_dir and not os.path.isabs(path):
            path = os.path.join(base_dir, path)
        robot = load_urdf(path, data.get('base_link'), data.get('tip_link'), name=name)
        over = data.get('limits') or {}
        given = {}
        unknown = sorted(map(str, set(over) - {'velocity', 'acceleration', 'jerk'}))
        if unknown:
            raise KinematicsError(f'{where}.limits: unknown field(s) {shorten(unknown)} '
                                  f'(a URDF robot file may give velocity, acceleration and '
                                  f'jerk)')
        for key in ('velocity', 'acceleration', 'jerk'):
            if key in over:
                try:
                    given[key] = vector(over[key], f'{where}.limits.{key}', robot.n,
                                        positive=True)
                except SpecError as exc:
                    raise KinematicsError(str(exc)) from None
        if given:
            robot.limits = dataclasses.replace(robot.limits, **given)
        return robot
    robot = Robot(str(name), dh_elements(data, where), source=where)
    jerk = jerk_limits(data['joints'], where)
    if jerk is not None:
        robot.limits = dataclasses.replace(robot.limits, jerk=jerk)
    return robot


def load_urdf(source, base_link=None, tip_link=None, name=None):
    """Robot from a URDF (path or XML string): the serial chain from ``base_link`` to ``tip_link``.

    Joint types revolute, continuous, prismatic and fixed; ``<origin xyz rpy>`` (rpy = fixed-axis
    roll, pitch, yaw), ``<axis xyz>`` (default 1 0 0), ``<limit lower upper velocity>``
    (required for revolute and prismatic). URDF has no acceleration limits: they are ``inf``
    unless a robot YAML wrapping the URDF gives them. ``base_link`` defaults to the root of the
    tree, ``tip_link`` to its only leaf. The tool frame is the tip link frame; link frames are
    the child links of the movable joints.
    """
    return Robot.from_urdf(source, base_link, tip_link, name=name)


def builtin_robots():
    """Names of the builtin robot files in ``trajectory_planner/robots``."""
    if not os.path.isdir(ROBOTS_DIR):
        return []
    return sorted(os.path.splitext(f)[0] for f in os.listdir(ROBOTS_DIR)
                  if f.endswith(('.yaml', '.yml')))


_CACHE = {}


def load_robot(name_or_path):
    """Robot from a builtin name (``lab_3dof``, ``puma560``, ``ur5e``) or a file path.

    Files: robot YAML (see :func:`robot_from_dict`) or ``.urdf``. Builtin robots are cached (the
    returned object is shared; treat it as read-only).
    """
    if isinstance(name_or_path, Robot):
        return name_or_path
    key = str(name_or_path)
    if key in builtin_robots():
        if key not in _CACHE:
            _CACHE[key] = _load_file(os.path.join(ROBOTS_DIR, key + '.yaml'))
        return _CACHE[key]
    if os.path.isfile(key):
        return _load_file(key)
    raise KinematicsError(f'unknown robot {shorten(key)}: not a builtin '
                          f'({", ".join(builtin_robots())}) and no such file')


def _load_file(path):
    if path.endswith('.urdf') or path.endswith('.xml'):
        return load_urdf(path)
    where = os.path.basename(path)
    try:
        text = read_text(path, where)
        if text.lstrip().startswith('<'):
            return load_urdf(path)
        data = load_document(text, '', where)
    except SpecError as exc:
        raise KinematicsError(str(exc)) from None
    return robot_from_dict(data, where=where, base_dir=os.path.dirname(os.path.abspath(path)))


def urdf_source(name_or_path):
    """Path of the URDF file a robot (builtin name or file) is or refers to, or None (a DH
    robot file)."""
    key = str(name_or_path)
    path = os.path.join(ROBOTS_DIR, key + '.yaml') if key in builtin_robots() else key
    if not os.path.isfile(path):
        return None
    if path.endswith(('.urdf', '.xml')):
        return path
    try:
        text = read_text(path, os.path.basename(path))
        if text.lstrip().startswith('<'):
            return path
        data = load_document(text, '', os.path.basename(path))
    except SpecError:
        return None
    ref = data.get('urdf') if isinstance(data, dict) else None
    if not isinstance(ref, str):
        return None
    return ref if os.path.isabs(ref) else os.path.join(os.path.dirname(os.path.abspath(path)),
                                                        ref)
