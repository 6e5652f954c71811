"""Reading and validating plan specs: the YAML/JSON loader, field checks, waypoints, the context.

A spec is a mapping read from YAML or JSON (duplicate keys refused). Every field is validated; a
bad one raises :class:`~trajectory_planner.errors.SpecError` whose message starts with the field
path (``waypoints[2].positions: expected 3 values, got 2``). Unknown fields are rejected, so that
a typo is never silently ignored. Numbers go through :func:`~trajectory_planner.limits.number`.
:class:`SpecContext` gives every profile handler the robot, joint names and limits, and
:class:`PlanResult` is what a handler returns.
"""

import difflib
import sys
from dataclasses import dataclass, field

import numpy as np

from ..errors import KinematicsError, PlanningError, SpecError
from ..inputs import MAX_FILE_BYTES, load_document, read_text, shorten
from ..inputs import key_text as _key_text
from ..kinematics import load_robot
from ..limits import describe_value as _kind
from ..limits import number, vector

__all__ = [
    'PlanResult', 'SpecContext', 'Waypoints', 'WAYPOINT_FIELDS', 'load_spec', 'parse_spec_text',
    'mapping', 'choice', 'check_fields', 'parse_waypoints', 'robot_name',
]


@dataclass
class PlanResult:
    """A planned trajectory plus what the output needs besides q, qd, qdd.

    ``extra`` maps an output field name (e.g. ``ee_position``) to a function of an array of times
    (N,) returning an (N, k) array; each output point then carries that field. ``warnings`` are
    printed by the CLI on stderr. ``vmax``/``amax``/``jmax`` are the limits in force (or None).
    """

    trajectory: object
    extra: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)
    vmax: object = None
    amax: object = None
    info: dict = field(default_factory=dict)
    jmax: object = None


# ------------------------------------------------------------------------------------------------
# loading
# ------------------------------------------------------------------------------------------------

def load_spec(source):
    """Read a spec: a path (YAML or JSON), ``'-'`` for stdin, or an already parsed mapping.

    Returns a dict. Missing, unreadable or oversized files, malformed YAML/JSON, documents over
    the bounds of :mod:`trajectory_planner.inputs` and non-mapping documents raise
    :class:`SpecError` with field ``spec``.
    """
    if isinstance(source, dict):
        return source
    if source == '-' or source is sys.stdin:
        text, where = sys.stdin.read(MAX_FILE_BYTES + 1), 'stdin'
    else:
        text, where = read_text(source), str(source)
    return parse_spec_text(text, where)


def parse_spec_text(text, where='spec'):
    """Parse YAML or JSON text (JSON is tried first when the text starts with ``{``)."""
    if not text.strip():
        raise SpecError('spec', f'{where} is empty')
    data = load_document(text, where)
    if not isinstance(data, dict):
        raise SpecError('spec', f'{where}: expected a mapping of fields, got '
                                f'{_kind(data)}')
    return data


def mapping(value, field):
    """Check that ``value`` is a mapping (dict) and return it."""
    if not isinstance(value, dict):
        raise SpecError(field, f'expected a mapping, got {_kind(value)}')
    return value


def choice(value, field, options):
    """Check that ``value`` is one of the strings ``options``."""
    if not isinstance(value, str) or value not in options:
        raise SpecError(field, f'unknown value {shorten(value)}; expected one of: '
                               f'{", ".join(options)}')
    return value


def check_fields(mapping_, allowed, where=''):
    """Reject keys of ``mapping_`` not in ``allowed`` (with a did-you-mean hint)."""
    for key in mapping_:
        if key in allowed:
            continue
        path = f'{where}.{_key_text(key)}' if where else _key_text(key)
        hint = difflib.get_close_matches(str(key), list(allowed), n=1)
        tip = f" (did you mean '{hint[0]}'?)" if hint else ''
        raise SpecError(path, f'unknown field{tip}; known fields: {", ".join(sorted(allowed))}')


# ------------------------------------------------------------------------------------------------
# context shared by the handlers: robot, joint names, limits
# ------------------------------------------------------------------------------------------------

class SpecContext:
    """What every handler needs besides its own fields: the robot, joint names and limits.

    ``ctx.robot`` loads ``spec['robot']`` on first use (None when absent);
    ``ctx.joint_names(n)`` and ``ctx.limits(n)`` resolve and validate those fields.
    ``ctx.warn(text)`` adds a warning to the result.
    """

    def __init__(self, spec, allow_violations=False):
        self.spec = spec
        self.allow_violations = bool(allow_violations)
        self.warnings = []
        self.limit_source = {}
        self._robot = False

    @property
    def robot(self):
        """The loaded robot (kinematics.Robot) or None when the spec names none."""
        if self._robot is False:
            value = self.spec.get('robot')
            if value is None:
                self._robot = None
            else:
                if not isinstance(value, str) or not value.strip():
                    raise SpecError('robot', f'expected a builtin robot name or a robot file '
                                             f'path, got {_kind(value)}')
                try:
                    self._robot = load_robot(value)
                except (KinematicsError, PlanningError) as exc:
                    raise SpecError('robot', str(exc)) from None
                except (OSError, ValueError) as exc:
                    raise SpecError('robot', f'cannot load {value!r}: {exc}') from None
        return self._robot

    def warn(self, text):
        """Record a warning (printed by the CLI on stderr)."""
        self.warnings.append(text)

    def n_joints(self, default=None):
        """Joint count from ``joint_names``, else the robot, else ``default``."""
        names = self.spec.get('joint_names')
        if isinstance(names, (list, tuple)):
            return len(names)
        if self.robot is not None:
            return len(self.robot.joint_names)
        return default

    def joint_names(self, n):
        """Validated joint names for ``n`` joints: the spec's, the robot's, or joint1..n."""
        names = self.spec.get('joint_names')
        robot = self.robot
        if names is None:
            if robot is not None:
                rn = list(robot.joint_names)
                if len(rn) != n:
                    raise SpecError('robot', f'{robot_name(robot)} has {len(rn)} joints, '
                                             f'the spec has {n} values per waypoint')
                return rn
            return [f'joint{i + 1}' for i in range(n)]
        if not isinstance(names, (list, tuple)):
            raise SpecError('joint_names', f'expected a list of names, got {_kind(names)}')
        if len(names) != n:
            raise SpecError('joint_names', f'expected {n} names, got {len(names)}')
        for i, nm in enumerate(names):
            if not isinstance(nm, str) or not nm.strip():
                raise SpecError(f'joint_names[{i}]', f'expected a non-empty name, got '
                                                     f'{_kind(nm)}')
        seen = set()
        for nm in names:
            if nm in seen:
                raise SpecError('joint_names', f'duplicate name {nm!r}')
            seen.add(nm)
        if robot is not None and len(robot.joint_names) != n:
            raise SpecError('joint_names', f'{robot_name(robot)} has '
                                           f'{len(robot.joint_names)} joints, got {n} names')
        return list(names)

    def limits(self, n):
        """(vmax, amax): per-joint arrays or None each, with ``field`` names for messages.

        Spec ``limits`` entries win; a missing entry falls back to the robot's limits (used
        only when the robot gives a finite positive limit for every joint).
        """
        vmax = amax = None
        self.limit_source = {}
        lim = self.spec.get('limits')
        if lim is not None:
            mapping(lim, 'limits')
            check_fields(lim, ('velocity', 'acceleration', 'jerk'), 'limits')
            if lim.get('velocity') is not None:
                vmax = vector(lim['velocity'], 'limits.velocity', n, positive=True,
                              broadcast=True)
                self.limit_source['velocity'] = 'limits.velocity'
            if lim.get('acceleration') is not None:
                amax = vector(lim['acceleration'], 'limits.acceleration', n, positive=True,
                              broadcast=True)
                self.limit_source['acceleration'] = 'limits.acceleration'
        robot = self.robot
        if robot is not None and (vmax is None or amax is None):
            rl = getattr(robot, 'limits', None)
            for key in ('velocity', 'acceleration'):
                if (key == 'velocity' and vmax is not None) or \
                        (key == 'acceleration' and amax is not None):
                    continue
                val = getattr(rl, key, None) if rl is not None else None
                if val is None:
                    continue
                arr = np.asarray(val, dtype=float).ravel()
                if arr.shape != (n,):
                    continue
                usable = np.isfinite(arr) & (arr > 0)
                if not usable.all():
                    if usable.any():
                        j = int(np.argmin(usable))
                        self.warn(f'robot: {robot_name(robot)} gives no {key} limit for '
                                  f'{robot.joint_names[j]}, so its {key} limits are not used; '
                                  f'give limits.{key} to have them checked')
                    continue
                if key == 'velocity':
                    vmax = arr
                else:
                    amax = arr
                self.limit_source[key] = f'{robot_name(robot)} {key} limits'
        return vmax, amax

    def jerk_limit(self, n, robot=False):
        """The jerk limits (n,) in force, or None: the spec's ``limits.jerk`` (one value or one
        per joint, rad/s^3 or m/s^3), else with ``robot`` the robot's jerk limits (None when it
        has none). Only the jerk-limited profile takes the robot's: the other laws step their
        acceleration, and a robot's jerk limit is not a reason to refuse them; an explicit
        ``limits.jerk`` is checked whatever the profile."""
        lim = self.spec.get('limits')
        if isinstance(lim, dict) and lim.get('jerk') is not None:
            self.limit_source['jerk'] = 'limits.jerk'
            return vector(lim['jerk'], 'limits.jerk', n, positive=True, broadcast=True)
        rl = getattr(self.robot, 'limits', None) if robot and self.robot is not None else None
        jerk = getattr(rl, 'jerk', None)
        if jerk is None or np.shape(jerk) != (n,):
            return None
        self.limit_source['jerk'] = f'{robot_name(self.robot)} jerk limits'
        return np.asarray(jerk, dtype=float)


def robot_name(robot):
    """``robot 'name'`` for messages."""
    return f"robot '{getattr(robot, 'name', '?')}'"


# ------------------------------------------------------------------------------------------------
# waypoints
# ------------------------------------------------------------------------------------------------

@dataclass
class Waypoints:
    """Validated waypoints: times (m,) or None, q (m, n), per-waypoint qd/qdd (None if absent)."""

    times: object
    q: np.ndarray
    qd: list
    qdd: list

    @property
    def m(self):
        """Number of waypoints."""
        return self.q.shape[0]


WAYPOINT_FIELDS = ('time', 'positions', 'velocities', 'accelerations')


def parse_waypoints(value, n=None, min_points=2):
    """Validate ``waypoints``; ``n`` (joint count) defaults to the first waypoint's length."""
    if not isinstance(value, (list, tuple)):
        raise SpecError('waypoints', f'expected a list of waypoints, got {_kind(value)}')
    if len(value) < min_points:
        raise SpecError('waypoints', f'expected at least {min_points} waypoints, got '
                                     f'{len(value)}')
    q, qd, qdd, times = [], [], [], []
    for i, wp in enumerate(value):
        where = f'waypoints[{i}]'
        mapping(wp, where)
        check_fields(wp, WAYPOINT_FIELDS, where)
        if 'positions' not in wp:
            raise SpecError(f'{where}.positions', 'missing (every waypoint needs positions)')
        if n is None:
            if not isinstance(wp['positions'], (list, tuple)) or not wp['positions']:
                raise SpecError(f'{where}.positions', f'expected a list of numbers, got '
                                                      f'{_kind(wp["positions"])}')
            n = len(wp['positions'])
        q.append(vector(wp['positions'], f'{where}.positions', n))
        for key, out in (('velocities', qd), ('accelerations', qdd)):
            out.append(None if wp.get(key) is None else vector(wp[key], f'{where}.{key}', n))
        times.append(None if wp.get('time') is None else number(wp['time'], f'{where}.time'))
    given = [t is not None for t in times]
    if any(given) and not all(given):
        i = given.index(False) if given[0] else given.index(True)
        if given[0]:
            raise SpecError(f'waypoints[{i}].time', 'missing; give a time for every waypoint '
                                                    'or for none (then limits set the timing)')
        raise SpecError(f'waypoints[{i}].time', 'given, but waypoints[0].time is not; give a '
                                                'time for every waypoint or for none')
    t = None
    if all(given):
        t = np.array(times)
        for i in range(1, t.size):
            if not t[i] > t[i - 1]:
                raise SpecError(f'waypoints[{i}].time',
                                f'times must increase: {t[i]:g} is not after '
                                f'waypoints[{i - 1}].time = {t[i - 1]:g} (segment duration '
                                f'{t[i] - t[i - 1]:g} s must be positive)')
    return Waypoints(t, np.array(q), qd, qdd)


