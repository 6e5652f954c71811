"""URDF serial chains to chain elements: the joints from a base link to a tip link.

Joint types revolute, continuous, prismatic and fixed; ``<origin xyz rpy>``, ``<axis xyz>`` and
``<limit>`` are read, everything else (inertia, geometry, ...) is ignored. Placeholder limits
(lower = upper, velocity = 0) mean "no limit given" (inf), as robot_state_publisher and Pinocchio
read them. ``<mimic joint multiplier offset>`` joints are dependent: q = multiplier q_source +
offset; the robot's DOF are the independent joints (a source off the chain is one of them).
"""

import math
import os
import xml.etree.ElementTree as ET

import numpy as np

from ..errors import KinematicsError
from ..inputs import shorten
from .rotations import xyz_rpy

__all__ = ['urdf_elements', 'urdf_joints']


def _floats(text, count, where):
    try:
        vals = [float(x) for x in text.split()]
    except ValueError:
        raise KinematicsError(f'{where}: expected {count} numbers, got {shorten(text)}') from None
    if len(vals) != count or not all(math.isfinite(v) for v in vals):
        raise KinematicsError(f'{where}: expected {count} finite numbers, got {shorten(text)}')
    return vals


def _limit_attr(lim, key, w):
    text = lim.get(key)
    if text is None:
        return None
    try:
        v = float(text)
    except ValueError:
        raise KinematicsError(f'{w}: <limit {key}="{text}">: expected a number') from None
    if math.isnan(v):
        raise KinematicsError(f'{w}: <limit {key}="{text}">: expected a number')
    return v


def _urdf_limits(lim, jt, w):
    """((lower, upper), velocity) of a joint's ``<limit>`` as robot_state_publisher reads it.

    Placeholder values mean "no limit given" and become inf: lower = upper (both 0 by default)
    for the position, velocity = 0 (or absent) for the velocity. Continuous joints have no
    position limits. revolute and prismatic joints need a ``<limit>`` element (as in urdfdom).
    """
    if lim is None:
        if jt != 'continuous':
            raise KinematicsError(f'{w}: {jt} joint without <limit> (URDF requires one for '
                                  f'revolute and prismatic joints)')
        return (-math.inf, math.inf), math.inf
    lo, hi = _limit_attr(lim, 'lower', w), _limit_attr(lim, 'upper', w)
    vel = _limit_attr(lim, 'velocity', w)
    lo = 0.0 if lo is None else lo
    hi = 0.0 if hi is None else hi
    if jt == 'continuous' or lo == hi:
        lo_hi = (-math.inf, math.inf)
    elif lo > hi:
        raise KinematicsError(f'{w}: <limit lower="{lim.get("lower")}" '
                              f'upper="{lim.get("upper")}">: lower is above upper')
    else:
        lo_hi = (lo, hi)
    if vel is None or vel == 0.0:
        vel = math.inf
    elif vel < 0:
        raise KinematicsError(f'{w}: <limit velocity="{lim.get("velocity")}">: must not be '
                              f'negative (0: no limit given)')
    return lo_hi, vel


def _origin(el, w):
    """4x4 transform of a joint's ``<origin xyz rpy>`` (identity when absent)."""
    org = el.find('origin')
    if org is None:
        return np.eye(4)
    return xyz_rpy(_floats(org.get('xyz', '0 0 0'), 3, f'{w} origin xyz'),
                   _floats(org.get('rpy', '0 0 0'), 3, f'{w} origin rpy'))


def _movable(el, w):
    """(type, unit axis, (lower, upper), velocity, acceleration) of a movable joint element."""
    jt = el.get('type')
    if jt not in ('revolute', 'continuous', 'prismatic'):
        raise KinematicsError(f'{w}: joint type {shorten(jt)} not supported '
                              '(revolute, continuous, prismatic, fixed)')
    ax = el.find('axis')
    axis = np.array(_floats(ax.get('xyz', '1 0 0'), 3, f'{w} axis')
                    if ax is not None else [1.0, 0.0, 0.0])
    norm = np.linalg.norm(axis)
    if norm < 1e-12:
        raise KinematicsError(f'{w}: axis is zero')
    lo_hi, vel = _urdf_limits(el.find('limit'), jt, w)
    return jt, tuple(axis / norm), lo_hi, vel, math.inf     # URDF has no acceleration limits


def _mimic(el, by_name, w):
    """('mimic', source, multiplier, offset) of a joint's ``<mimic>`` element, or None."""
    mm = el.find('mimic')
    if mm is None:
        return None
    src = mm.get('joint')
    if src not in by_name:
        raise KinematicsError(f'{w}: <mimic joint="{src}">: no such joint')
    if by_name[src].get('type') == 'fixed':
        raise KinematicsError(f'{w}: <mimic joint="{src}">: that joint is fixed')
    if by_name[src].find('mimic') is not None:
        raise KinematicsError(f'{w}: <mimic joint="{src}">: that joint is itself a mimic joint')
    vals = []
    for key, default in (('multiplier', 1.0), ('offset', 0.0)):
        text = mm.get(key)
        try:
            v = default if text is None else float(text)
        except ValueError:
            raise KinematicsError(f'{w}: <mimic {key}="{text}">: expected a number') from None
        if not math.isfinite(v):
            raise KinematicsError(f'{w}: <mimic {key}="{text}">: expected a finite number')
        vals.append(v)
    return ('mimic', src, vals[0], vals[1])


def _read_tree(source, name=None):
    """(root element, source label, link names, {child link: (joint element, parent link)}) of
    a URDF (path or XML string), checked to be a tree."""
    try:
        if isinstance(source, str) and source.lstrip().startswith('<'):
            root = ET.fromstring(source)
            where = name or 'urdf'
        else:
            root = ET.parse(source).getroot()
            where = os.path.basename(str(source))
    except ET.ParseError as exc:
        raise KinematicsError(f'URDF {source if len(str(source)) < 80 else ""}: not valid XML '
                              f'({exc})') from None
    except OSError as exc:
        raise KinematicsError(f'URDF {shorten(str(source))}: cannot read '
                              f'({exc.strerror})') from None
    if root.tag != 'robot':
        raise KinematicsError(f'{where}: root element must be <robot>, got <{root.tag}>')
    links = {el.get('name') for el in root.findall('link')}
    if not links:
        raise KinematicsError(f'{where}: the <robot> has no <link> elements')
    parent_of = {}
    for el in root.findall('joint'):
        jn = el.get('name')
        jt = el.get('type')
        p, c = el.find('parent'), el.find('child')
        if jn is None or jt is None or p is None or c is None:
            raise KinematicsError(f'{where}: joint {shorten(jn)} needs name, type, <parent> and '
                                  f'<child>')
        pl, cl = p.get('link'), c.get('link')
        for lk in (pl, cl):
            if lk not in links:
                raise KinematicsError(f'{where}: joint {shorten(jn)} refers to unknown link '
                                      f'{shorten(lk)}')
        if cl in parent_of:
            raise KinematicsError(f'{where}: link {shorten(cl)} has two parent joints '
                                  f'({shorten(parent_of[cl][0].get("name"))} and {shorten(jn)}): '
                                  'the URDF has a loop or is not a tree')
        parent_of[cl] = (el, pl)
    for start in sorted(parent_of):  # a URDF is a tree: following parents must end at a root
        link, seen = start, {start}
        while link in parent_of:
            link = parent_of[link][1]
            if link in seen:
                raise KinematicsError(f'{where}: the URDF has a loop through link {shorten(link)} '
                                      f'(joint {shorten(parent_of[link][0].get("name"))})')
            seen.add(link)
    return root, where, links, parent_of


def urdf_elements(source, base_link=None, tip_link=None, name=None):
    """Robot name, chain elements and source label of the serial chain of a URDF (path or XML
    string) from ``base_link`` to ``tip_link`` (defaults: the root of the tree, its only leaf).

    The tool frame is the tip link frame; link frames are the child links of the movable joints.
    What is read and required is listed at :func:`~.loaders.load_urdf`.
    """
    root, where, links, parent_of = _read_tree(source, name)
    roots = sorted(links - set(parent_of))
    children = {pl for _, pl in parent_of.values()}
    leaves = sorted(links - children)
    if base_link is None:
        if len(roots) != 1:
            raise KinematicsError(f'{where}: cannot pick a base link, roots are {roots} '
                                  '(a loop leaves no root); give base_link')
        base_link = roots[0]
    if base_link not in links:
        raise KinematicsError(f'{where}: base link {shorten(base_link)} not found')
    if tip_link is None:
        if len(leaves) != 1:
            raise KinematicsError(f'{where}: tip link not given and the tree has leaves '
                                  f'{leaves}; give tip_link (fk: --tip)')
        tip_link = leaves[0]
    if tip_link not in links:
        raise KinematicsError(f'{where}: tip link {shorten(tip_link)} not found')
    chain = []
    link = tip_link
    seen = {link}
    while link != base_link:
        if link not in parent_of:
            raise KinematicsError(f'{where}: tip link {shorten(tip_link)} is not below base link '
                                  f'{shorten(base_link)}')
        el, link = parent_of[link]
        if link in seen:
            raise KinematicsError(f'{where}: the URDF has a loop through link {shorten(link)}')
        seen.add(link)
        chain.append(el)
    chain.reverse()
    by_name = {el.get('name'): el for el, _ in parent_of.values()}
    in_chain = {el.get('name') for el in chain}
    elements, sources = [('base', base_link)], []
    for el in chain:
        jn, jt = el.get('name'), el.get('type')
        w = f'{where}: joint {shorten(jn)}'
        elements.append(('fixed', _origin(el, w)))
        if jt == 'fixed':
            continue
        mimic = _mimic(el, by_name, w)
        elements += [('joint', jn) + _movable(el, w) + (mimic,),
                     ('frame', el.find('child').get('link'))]
        if mimic is not None and mimic[1] not in in_chain and mimic[1] not in sources:
            sources.append(mimic[1])
    elements.append(('tool', tip_link))
    # a mimic joint whose source is off the chain: the source is a DOF of this chain too
    elements += [('source', sn) + _movable(by_name[sn], f'{where}: joint {shorten(sn)}')
                 for sn in sources]
    rname = name or root.get('name') or 'robot'
    return rname, elements, where


def urdf_joints(source, name=None):
    """Every joint of a URDF (path or XML string), parents before children, as dicts
    ``{name, type, parent, child, origin (4x4), axis (unit 3-vector; None for fixed joints),
    mimic (None or ('mimic', source, multiplier, offset))}``: the whole tree, as
    robot_state_publisher reads it for ``/tf``. The checks are :func:`urdf_elements`'."""
    _, where, links, parent_of = _read_tree(source, name)
    by_name = {el.get('name'): el for el, _ in parent_of.values()}
    children = {}
    for child, (_, parent) in parent_of.items():
        children.setdefault(parent, []).append(child)
    out = []
    stack = sorted(links - set(parent_of), reverse=True)
    while stack:                        # depth first from the roots: parents come first
        link = stack.pop()
        for child in sorted(children.get(link, ()), reverse=True):
            el = parent_of[child][0]
            jn, jt = el.get('name'), el.get('type')
            w = f'{where}: joint {shorten(jn)}'
            axis = None if jt == 'fixed' else _movable(el, w)[1]
            out.append({'name': jn, 'type': jt, 'parent': link, 'child': child,
                        'origin': _origin(el, w), 'axis': axis,
                        'mimic': None if jt == 'fixed' else _mimic(el, by_name, w)})
            stack.append(child)
    return out
