"""Plan specs: a YAML/JSON mapping -> validated request -> :class:`~.trajectory.Trajectory`.

A spec names a ``profile`` and, for joint-space profiles, a list of ``waypoints`` (see DESIGN.md,
``trajectory-planner plan``). Every field is validated; a bad one raises
:class:`~.errors.SpecError` whose message starts with the field path
(``waypoints[2].positions: expected 3 values, got 2``). Unknown fields are rejected, so that a typo
is never silently ignored. Numbers may be written as plain numbers or as short arithmetic strings
over ``pi`` (``"-pi/4"``).

Profiles are looked up in :data:`PROFILES`; :func:`register_profile` adds one (task-space profiles
register themselves from their own module, see ``PLUGIN_MODULES``). A handler receives the spec
mapping and a :class:`SpecContext` and returns a :class:`PlanResult`.

Joint-space profile mapping (2 waypoints = point-to-point law, more = via-point method):

- ``cubic``: ``profiles.cubic``; via points: ``multipoint.piecewise_cubic`` with
  ``via_velocities`` (heuristic (default) | zero | given; ``continuous`` = the C2 cubic spline).
- ``quintic``: ``profiles.quintic``; via points: ``multipoint.piecewise_quintic`` (via qd/qdd
  from the C2 spline by default = ``continuous``; heuristic | zero | given: via qdd = 0 unless
  every via gives ``accelerations``).
- ``sinusoidal``: ``profiles.sinusoidal``; point-to-point only.
- ``lspb``: ``profiles.lspb`` with ``cruise_velocity`` V (times needed), else
  ``profiles.trapezoidal`` (time-optimal, or stretched to the given tf); via points:
  ``multipoint.lspb_via`` with blend acceleration = the acceleration limit (passes near vias).
- ``trapezoidal``: ``profiles.trapezoidal`` (needs limits); via points as ``lspb``.
- ``spline``: ``multipoint.cubic_spline`` (C2, clamped end velocities).
- ``polynomial``: ``multipoint.polynomial`` (one polynomial through all waypoints).

``via_velocities`` applies to cubic and quintic with via points only and ``cruise_velocity`` to
lspb only; given anywhere else they are refused (SpecError on the field), never ignored.

Times omitted (all of them): ``multipoint.plan_via`` / the profiles' limit-driven timing pick
the shortest synchronized times (velocity and acceleration limits both required). Times given
with limits in force: the result is checked (:func:`enforce_limits`), never clamped.
"""

import difflib
import json
import math
import sys
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from .errors import InfeasibleError, KinematicsError, LimitError, PlanningError, SpecError
from .limits import describe_value as _kind
from .limits import number, vector

__all__ = [
    'PROFILES', 'PLUGIN_MODULES', 'PLUGIN_ERRORS', 'COMMON_FIELDS', 'MAX_SAMPLES', 'PlanResult',
    'ProfileEntry', 'SpecContext', 'Waypoints', 'JointRequest', 'register_profile',
    'known_profiles', 'load_spec', 'parse_spec_text', 'plan_spec', 'parse_joint_request',
    'plan_joint_request', 'enforce_limits', 'check_finite', 'sample_times', 'parse_times',
    'result_to_dict', 'trajectory_to_dict', 'result_to_csv', 'number', 'vector', 'mapping',
    'choice', 'check_fields', 'parse_waypoints',
]

# ------------------------------------------------------------------------------------------------
# results and the profile registry
# ------------------------------------------------------------------------------------------------


@dataclass
class PlanResult:
    """A planned trajectory plus what the output needs besides q, qd, qdd.

    ``extra`` maps an output field name (e.g. ``ee_position``) to a function of an array of times
    (N,) returning an (N, k) array; each output point then carries that field. ``warnings`` are
    printed by the CLI on stderr. ``vmax``/``amax`` are the limits in force (or None).
    """

    trajectory: object
    extra: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)
    vmax: object = None
    amax: object = None
    info: dict = field(default_factory=dict)


@dataclass
class ProfileEntry:
    """A registered profile: ``handler(spec, ctx) -> PlanResult`` and its own top-level fields."""

    handler: object
    fields: tuple
    summary: str = ''


PROFILES = {}
"""Profile name -> :class:`ProfileEntry`. Use :func:`register_profile` to add to it."""

PLUGIN_MODULES = ['trajectory_planner.task_space']
"""Modules imported (once, when present) before a profile lookup; they call register_profile."""

COMMON_FIELDS = ('profile', 'robot', 'joint_names', 'limits')
"""Top-level fields every profile accepts."""

PLUGIN_ERRORS = {}
"""Plugin module -> why it failed to import (reported with unknown-profile errors)."""

_plugins_loaded = False


def register_profile(name, handler, fields=(), summary=''):
    """Register ``handler(spec, ctx) -> PlanResult`` for ``profile: name``.

    ``fields`` are the top-level spec fields this profile accepts besides :data:`COMMON_FIELDS`;
    any other field is rejected as unknown before the handler runs. Re-registering replaces.
    """
    PROFILES[name] = ProfileEntry(handler, tuple(fields), summary)
    return handler


def _load_plugins():
    global _plugins_loaded
    if _plugins_loaded:
        return
    _plugins_loaded = True
    import importlib
    for mod in PLUGIN_MODULES:
        try:
            importlib.import_module(mod)
        except ModuleNotFoundError as exc:
            if exc.name != mod:         # the plugin exists but is broken: say so when needed
                PLUGIN_ERRORS[mod] = f'{type(exc).__name__}: {exc}'
        except Exception as exc:        # noqa: BLE001 -- a broken plugin must not break the rest
            PLUGIN_ERRORS[mod] = f'{type(exc).__name__}: {exc}'


def known_profiles():
    """Sorted names of the registered profiles (plugins included)."""
    _load_plugins()
    return sorted(PROFILES)


# ------------------------------------------------------------------------------------------------
# loading
# ------------------------------------------------------------------------------------------------

def load_spec(source):
    """Read a spec: a path (YAML or JSON), ``'-'`` for stdin, or an already parsed mapping.

    Returns a dict. Missing files, malformed YAML/JSON and non-mapping documents raise
    :class:`SpecError` with field ``spec``.
    """
    if isinstance(source, dict):
        return source
    if source == '-' or source is sys.stdin:
        text, where = sys.stdin.read(), 'stdin'
    else:
        path = Path(source)
        try:
            text = path.read_text(encoding='utf-8')
        except FileNotFoundError:
            raise SpecError('spec', f'file not found: {source}') from None
        except IsADirectoryError:
            raise SpecError('spec', f'is a directory, not a spec file: {source}') from None
        except (OSError, UnicodeDecodeError) as exc:
            raise SpecError('spec', f'cannot read {source}: {exc}') from None
        where = str(source)
    return parse_spec_text(text, where)


def _unique_pairs(pairs):
    out = {}
    for key, value in pairs:
        if key in out:
            raise SpecError(_key_text(key), 'given twice in the same mapping')
        out[key] = value
    return out


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that refuses a key given twice in one mapping (the later would win silently)."""

    def construct_mapping(self, node, deep=False):
        """Build a mapping, rejecting duplicate keys with their line numbers."""
        seen = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                hash(key)
            except TypeError:
                continue                # let SafeLoader report unhashable keys
            if key in seen:
                a, b = seen[key] + 1, key_node.start_mark.line + 1
                where = f'line {a}' if a == b else f'lines {a} and {b}'
                raise SpecError(_key_text(key), f'given twice in the same mapping ({where})')
            seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)


def parse_spec_text(text, where='spec'):
    """Parse YAML or JSON text (JSON is tried first when the text starts with ``{``)."""
    stripped = text.lstrip()
    if not stripped:
        raise SpecError('spec', f'{where} is empty')
    data = None
    if stripped.startswith('{'):
        try:
            data = json.loads(text, object_pairs_hook=_unique_pairs)
        except json.JSONDecodeError:
            data = None                 # YAML flow mappings also start with '{'
    if data is None:
        try:
            data = yaml.load(text, Loader=_UniqueKeyLoader)    # a SafeLoader
        except yaml.YAMLError as exc:
            mark = getattr(exc, 'problem_mark', None)
            problem = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
            at = f' at line {mark.line + 1}, column {mark.column + 1}' if mark else ''
            raise SpecError('spec', f'malformed YAML/JSON in {where}{at}: {problem}') from None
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
        raise SpecError(field, f'unknown value {value!r}; expected one of: '
                               f'{", ".join(options)}')
    return value


def _key_text(key):
    """A mapping key as it appears in a field path (quoted when it is not a plain word)."""
    if isinstance(key, str) and key and key.isprintable() and key.strip() == key:
        return key
    return repr(key)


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
                from .kinematics import load_robot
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
                    raise SpecError('robot', f'{_robot_name(robot)} has {len(rn)} joints, '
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
        dup = [nm for i, nm in enumerate(names) if nm in names[:i]]
        if dup:
            raise SpecError('joint_names', f'duplicate name {dup[0]!r}')
        if robot is not None and len(robot.joint_names) != n:
            raise SpecError('joint_names', f'{_robot_name(robot)} has '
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
            check_fields(lim, ('velocity', 'acceleration'), 'limits')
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
                        self.warn(f'robot: {_robot_name(robot)} gives no {key} limit for '
                                  f'{robot.joint_names[j]}, so its {key} limits are not used; '
                                  f'give limits.{key} to have them checked')
                    continue
                if key == 'velocity':
                    vmax = arr
                else:
                    amax = arr
                self.limit_source[key] = f'{_robot_name(robot)} {key} limits'
        return vmax, amax


def _robot_name(robot):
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


# ------------------------------------------------------------------------------------------------
# joint-space profiles
# ------------------------------------------------------------------------------------------------

JOINT_PROFILE_FIELDS = ('waypoints', 'via_velocities', 'cruise_velocity', 'guarded')
VIA_VELOCITY_MODES = ('heuristic', 'zero', 'continuous', 'given')
GUARDED_FIELDS = ('lift_off', 'set_down', 'fraction', 'slow')

# per profile: (nonzero end velocities ok, end accelerations ok, via points ok)
_JOINT_RULES = {
    'cubic': (True, False, True),
    'quintic': (True, True, True),
    'sinusoidal': (False, False, False),
    'lspb': (False, False, True),
    'trapezoidal': (False, False, True),
    'spline': (True, False, True),
    'polynomial': (True, True, True),
}
# spec via_velocities -> multipoint's `velocities` argument
_VIA_MODE_ARG = {'heuristic': 'heuristic', 'zero': 'zero', 'continuous': 'spline'}


@dataclass
class JointRequest:
    """A validated joint-space request (what :func:`plan_joint_request` plans)."""

    profile: str
    names: list
    wp: Waypoints
    vmax: object
    amax: object
    v0: np.ndarray
    vf: np.ndarray
    a0: np.ndarray
    af: np.ndarray
    method: str                  # plan_via method for 3+ waypoints ('cubic', 'spline', ...)
    method_kwargs: dict
    cruise: object = None        # lspb V (n,) or None
    guarded: object = None       # dict of profiles.guarded keyword arguments, or None


def _check_ends(profile, wp, rules):
    """Refuse end velocities/accelerations the profile cannot honour (nothing is dropped)."""
    end_vel, end_acc, _ = rules
    for i in (0, wp.m - 1):
        v, a = wp.qd[i], wp.qdd[i]
        if v is not None and not end_vel and np.any(v != 0):
            raise SpecError(f'waypoints[{i}].velocities',
                            f'the {profile} profile starts and ends at rest; nonzero end '
                            f'velocities need cubic, quintic, spline or polynomial')
        if a is not None and not end_acc:
            raise SpecError(f'waypoints[{i}].accelerations',
                            f'the {profile} profile cannot prescribe accelerations '
                            f'(quintic and polynomial can)')


def _via_method(profile, spec, wp, v0, vf, a0, af, ctx):
    """The plan_via method and its kwargs for the via points (validates via_velocities)."""
    mode = spec.get('via_velocities')
    if mode is not None:
        choice(mode, 'via_velocities', VIA_VELOCITY_MODES)
        if profile not in ('cubic', 'quintic'):
            raise SpecError('via_velocities', f'applies to the cubic and quintic profiles only, '
                                              f'not {profile}; remove it')
        if wp.m == 2:
            raise SpecError('via_velocities', 'there are no via points (2 waypoints); remove it '
                                              'or add via points')
    if mode is None and profile in ('cubic', 'quintic'):
        mode = 'heuristic' if profile == 'cubic' else 'continuous'
    vias = list(range(1, wp.m - 1))
    kw = {}
    if mode == 'given':
        missing = [i for i in vias if wp.qd[i] is None]
        if missing:
            raise SpecError(f'waypoints[{missing[0]}].velocities',
                            "missing; via_velocities is 'given', so every via point needs them")
        kw['velocities'] = np.array([v0] + [wp.qd[i] for i in vias] + [vf])
    else:
        given = [i for i in vias if wp.qd[i] is not None]
        if given:
            why = (f"via_velocities is '{mode}'" if mode else
                   f'the {profile} profile derives them')
            raise SpecError(f'waypoints[{given[0]}].velocities',
                            f"{why}; set via_velocities: given to use the waypoints' velocities")
        if mode is not None:
            kw['velocities'] = _VIA_MODE_ARG[mode]
    acc = [i for i in vias if wp.qdd[i] is not None]
    if acc:
        if profile != 'quintic':
            raise SpecError(f'waypoints[{acc[0]}].accelerations',
                            f'via accelerations are only used by the quintic profile, not '
                            f'{profile}')
        if len(acc) != len(vias):
            i = next(i for i in vias if wp.qdd[i] is None)
            raise SpecError(f'waypoints[{i}].accelerations',
                            'missing; give accelerations at every via point or at none')
        kw['accelerations'] = np.array([a0] + [wp.qdd[i] for i in vias] + [af])
    if profile == 'cubic':
        if isinstance(kw.get('velocities'), str) and kw['velocities'] == 'spline':
            return 'spline', {}
        return 'cubic', kw
    if profile == 'quintic':
        return 'quintic', kw
    return {'spline': 'spline', 'polynomial': 'polynomial', 'lspb': 'lspb',
            'trapezoidal': 'lspb', 'sinusoidal': None}[profile], kw


def _need_limits(vmax, amax, why, need=('velocity', 'acceleration')):
    missing = [k for k, v in (('velocity', vmax), ('acceleration', amax))
               if v is None and k in need]
    if missing:
        raise SpecError('limits', f'{why} needs {" and ".join(missing)} limits for every joint '
                                  f'(give limits: {{velocity: ..., acceleration: ...}} or a robot '
                                  f'that has them)')


def _parse_guarded(value, profile, wp, n, vmax, amax):
    if value is None or value is False:
        return None
    if value is True:
        value = {}
    mapping(value, 'guarded')
    check_fields(value, GUARDED_FIELDS, 'guarded')
    if wp.m != 2:
        raise SpecError('guarded', f'guarded motion is point-to-point: expected 2 waypoints, '
                                   f'got {wp.m}')
    if wp.times is not None:
        raise SpecError('guarded', 'guarded motion is timed by the limits (slow lift-off and '
                                   'set-down, fast free motion); omit the waypoint times')
    legs = {'lspb': 'trapezoidal', 'trapezoidal': 'trapezoidal', 'cubic': 'cubic',
            'quintic': 'quintic', 'sinusoidal': 'sinusoidal'}
    if profile not in legs:
        raise SpecError('guarded', f'the legs use a point-to-point law: profile must be one of '
                                   f'{", ".join(legs)}, got {profile}')
    _need_limits(vmax, amax, 'guarded motion')
    kw = {'profile': legs[profile]}
    for key in ('lift_off', 'set_down'):
        if value.get(key) is not None:
            kw[key] = vector(value[key], f'guarded.{key}', n, broadcast=True)
    if value.get('fraction') is not None:
        f = number(value['fraction'], 'guarded.fraction', nonnegative=True)
        if not f < 0.5:
            raise SpecError('guarded.fraction', f'must be in [0, 0.5), got {f:g}')
        kw['fraction'] = f
    if value.get('slow') is not None:
        s = number(value['slow'], 'guarded.slow', positive=True)
        if s > 1:
            raise SpecError('guarded.slow', f'must be in (0, 1] (a fraction of the limits), '
                                            f'got {s:g}')
        kw['slow'] = s
    return kw


def parse_joint_request(spec, ctx):
    """Validate the joint-space fields of ``spec``; returns a :class:`JointRequest`."""
    profile = spec['profile']
    rules = _JOINT_RULES[profile]
    if spec.get('waypoints') is None:
        raise SpecError('waypoints', 'missing (a list of at least 2 waypoints)')
    wp = parse_waypoints(spec['waypoints'], _common_length(spec['waypoints'], ctx))
    n = wp.q.shape[1]
    names = ctx.joint_names(n)
    vmax, amax = ctx.limits(n)
    _check_position_limits(ctx, wp)
    _check_ends(profile, wp, rules)
    if wp.m > 2 and not rules[2]:
        raise SpecError('waypoints', f'the {profile} profile is point-to-point (2 waypoints), '
                                     f'got {wp.m}; use cubic, quintic, spline, polynomial or '
                                     f'lspb for via points')
    v0, vf = _zeros_if_none(wp.qd[0], n), _zeros_if_none(wp.qd[-1], n)
    a0, af = _zeros_if_none(wp.qdd[0], n), _zeros_if_none(wp.qdd[-1], n)
    method, kw = _via_method(profile, spec, wp, v0, vf, a0, af, ctx)
    cruise = spec.get('cruise_velocity')
    if cruise is not None and profile != 'lspb':
        # DESIGN.md's spec catalogue lists cruise_velocity beside a cubic profile, so a spec
        # copied from it must plan: the field is reported (never silently dropped), not refused
        ctx.warn(f"cruise_velocity: applies to the lspb profile only (the lecture's V); "
                 f'not used by {profile}')
        cruise = None
    if cruise is not None:
        cruise = vector(cruise, 'cruise_velocity', n, broadcast=True)
        if wp.m != 2:
            raise SpecError('cruise_velocity', f'lspb through {wp.m} waypoints blends at the '
                                               f'acceleration limits; cruise_velocity is for 2 '
                                               f'waypoints')
    if cruise is not None:
        if wp.times is None:
            raise SpecError('cruise_velocity', 'needs waypoint times (V and tf together fix '
                                               'the blend time); without times the limits set '
                                               'the motion')
    guarded = _parse_guarded(spec.get('guarded'), profile, wp, n, vmax, amax)
    for i, key, value, lim in ((0, 'velocities', v0, vmax), (wp.m - 1, 'velocities', vf, vmax),
                               (0, 'accelerations', a0, amax),
                               (wp.m - 1, 'accelerations', af, amax)):
        if lim is not None and np.any(np.abs(value) > lim):
            j = int(np.argmax(np.abs(value) > lim))
            what = 'velocity' if key == 'velocities' else 'acceleration'
            raise SpecError(f'waypoints[{i}].{key}[{j}]',
                            f'{value[j]:.6g} exceeds the {what} limit {lim[j]:.6g} of '
                            f'{names[j]}')
    if wp.times is None:
        _need_limits(vmax, amax, 'limit-driven timing (waypoint times omitted)')
        from .multipoint import repeated_waypoint
        k = None if guarded is not None else repeated_waypoint(wp.q, v0, vf)
        if k is not None:
            raise SpecError(f'waypoints[{k}].positions',
                            f'equal to waypoints[{k - 1}].positions: with times omitted a '
                            f'segment with no motion has no duration for the limits to set; '
                            f'give times (a dwell) or remove the repeated waypoint')
    if profile == 'trapezoidal' and wp.m == 2:
        _need_limits(vmax, amax, 'the trapezoidal profile')
    if method == 'lspb' and wp.m > 2:
        _need_limits(vmax, amax, f'the {profile} profile through via points (blend '
                                 f'acceleration)', need=('acceleration',))
    return JointRequest(profile, names, wp, vmax, amax, v0, vf, a0, af, method, kw, cruise,
                        guarded)


def _common_length(waypoints, ctx):
    """Joint count: the most common positions length (so the odd field out gets the error)."""
    if not isinstance(waypoints, (list, tuple)):
        return ctx.n_joints()
    lengths = [len(w['positions']) for w in waypoints if isinstance(w, dict)
               and isinstance(w.get('positions'), (list, tuple)) and w['positions']]
    if not lengths:
        return ctx.n_joints()
    counts = {k: lengths.count(k) for k in lengths}
    return max(counts, key=lambda k: (counts[k], -lengths.index(k)))


def _zeros_if_none(value, n):
    return np.zeros(n) if value is None else value


def plan_joint_request(req):
    """Plan a :class:`JointRequest`; times given: built on them (limits checked afterwards)."""
    from . import multipoint, profiles

    wp, names = req.wp, req.names
    q0, qf = wp.q[0], wp.q[-1]
    vmax, amax = req.vmax, req.amax
    rest = not (req.v0.any() or req.vf.any() or req.a0.any() or req.af.any())
    if req.guarded is not None:
        return profiles.guarded(q0, qf, vmax, amax, joint_names=names, **req.guarded)
    if wp.m == 2 and req.profile in ('cubic', 'quintic', 'sinusoidal', 'lspb', 'trapezoidal'):
        if wp.times is None:
            if req.profile in ('lspb', 'trapezoidal'):
                return profiles.trapezoidal(q0, qf, vmax, amax, joint_names=names)
            if req.profile == 'sinusoidal' or rest:
                fn = getattr(profiles, req.profile)
                kw = {} if req.profile == 'sinusoidal' else {'v0': req.v0, 'vf': req.vf}
                return fn(q0, qf, 0.0, None, vmax=vmax, amax=amax, joint_names=names, **kw)
            # non-zero end conditions: iterate on the time like the via methods do
        else:
            t0, tf = wp.times
            if req.profile == 'cubic':
                return profiles.cubic(q0, qf, t0, tf, v0=req.v0, vf=req.vf, joint_names=names)
            if req.profile == 'quintic':
                return profiles.quintic(q0, qf, t0, tf, v0=req.v0, vf=req.vf, a0=req.a0,
                                        af=req.af, joint_names=names)
            if req.profile == 'sinusoidal':
                return profiles.sinusoidal(q0, qf, t0, tf, joint_names=names)
            if req.profile == 'lspb' and req.cruise is not None:
                return _field_errors('cruise_velocity', profiles.lspb, q0, qf, t0, tf,
                                     V=req.cruise, joint_names=names)
            # lspb without V, trapezoidal: the synchronized trapezoid stretched to tf
            _need_limits(vmax, amax, f'the {req.profile} profile without cruise_velocity')
            return _field_errors('waypoints[1].time', profiles.trapezoidal, q0, qf, vmax, amax,
                                 t0, tf, joint_names=names)
    kw = dict(req.method_kwargs)
    method = req.method
    if wp.m == 2 and method in ('cubic', 'quintic'):
        kw.pop('velocities', None)
    if method in ('quintic', 'polynomial'):
        kw.update(a0=req.a0, af=req.af)
    field_name = 'waypoints'
    if method == 'lspb':
        kw['acceleration'] = amax
        field_name = 'limits.acceleration'         # the blend acceleration is the limit
    if wp.times is not None:
        # build on the given times; limits are checked by the caller (so they can be waived)
        return _field_errors(field_name, multipoint.plan_via, wp.q, wp.times, method=method,
                             v0=req.v0, vf=req.vf, joint_names=names, **kw)
    return _field_errors(field_name, multipoint.plan_via, wp.q, None, method=method, vmax=vmax,
                         amax=amax, v0=req.v0, vf=req.vf, joint_names=names, **kw)


def _plan_joint(spec, ctx):
    """Handler for the joint-space profiles (see the module docstring for the mapping)."""
    req = parse_joint_request(spec, ctx)
    traj = plan_joint_request(req)
    info = {'profile': req.profile, 'timing': 'given' if req.wp.times is not None else 'limits',
            'method': req.method if req.wp.m > 2 else req.profile,
            'guarded': req.guarded is not None}
    check_finite(traj)
    result = PlanResult(traj, vmax=req.vmax, amax=req.amax, info=info)
    enforce_limits(ctx, result, hint=_min_time_hint(req))
    return result


def check_finite(traj, field_name='waypoints'):
    """Refuse a trajectory whose coefficients or values overflowed (extreme numbers or times)."""
    c = getattr(traj.curve, 'c', None)
    ok = c is None or bool(np.all(np.isfinite(c)))
    if ok:
        t = np.union1d(np.linspace(traj.t0, traj.tf, 257), traj.breakpoints)
        with np.errstate(over='ignore', invalid='ignore'):
            ok = all(np.all(np.isfinite(traj.evaluate(t, k))) for k in (0, 1, 2))
    if not ok:
        raise SpecError(field_name, 'the planned trajectory is not finite (positions, '
                                    'velocities or times too extreme to represent)')


def _min_time_hint(req):
    """For rest-to-rest point-to-point moves: the shortest duration the limits allow (text)."""
    if req.wp.times is None or req.wp.m != 2 or req.vmax is None or req.amax is None:
        return ''
    if req.v0.any() or req.vf.any() or req.a0.any() or req.af.any():
        return ''
    from . import profiles, timing
    q0, qf = req.wp.q
    try:
        if req.profile in ('cubic', 'quintic', 'sinusoidal'):
            T = float(np.max(timing.min_times_rest_to_rest(q0, qf, req.vmax, req.amax,
                                                           profile=req.profile)))
        elif req.profile in ('lspb', 'trapezoidal') and req.cruise is None:
            T = float(np.max(profiles.trapezoid_min_times(q0, qf, req.vmax, req.amax)))
        else:
            return ''
    except (AttributeError, ValueError):
        return ''
    return f' (the shortest {req.profile} duration for these limits is {T:.6g} s)'


def _field_errors(field_name, fn, *args, **kwargs):
    """Call a planner; InfeasibleError becomes a SpecError on ``field_name`` (message kept)."""
    try:
        return fn(*args, **kwargs)
    except SpecError:
        raise
    except InfeasibleError as exc:
        raise SpecError(field_name, str(exc)) from None


def _position_limits(ctx):
    robot = ctx.robot
    rl = getattr(robot, 'limits', None) if robot is not None else None
    pos = getattr(rl, 'position', None) if rl is not None else None
    if pos is None:
        return None
    pos = np.asarray(pos, dtype=float)
    if pos.ndim != 2 or pos.shape[1] != 2 or np.isnan(pos).any():
        return None
    return pos


def _check_position_limits(ctx, wp):
    pos = _position_limits(ctx)
    if pos is None or pos.shape[0] != wp.q.shape[1]:
        return
    lo, hi = pos[:, 0], pos[:, 1]
    bad = (wp.q < lo - 1e-12) | (wp.q > hi + 1e-12)
    if bad.any():
        i, j = map(int, np.argwhere(bad)[0])
        names = list(ctx.robot.joint_names)
        raise SpecError(f'waypoints[{i}].positions[{j}]',
                        f'{wp.q[i, j]:.6g} is outside the position limits [{lo[j]:.6g}, '
                        f'{hi[j]:.6g}] of {names[j]} ({_robot_name(ctx.robot)})')


def enforce_limits(ctx, result, hint=''):
    """Check ``result.trajectory`` against the limits in force; a violation raises SpecError.

    Velocity/acceleration peaks are exact for polynomial trajectories (timing.check_limits);
    the robot's position limits at the exact extremes of every segment. With
    ``ctx.allow_violations`` the violation becomes a warning instead. Plugins may call this too.
    """
    traj = result.trajectory
    problems = []
    if result.vmax is not None or result.amax is not None:
        from .timing import check_limits
        rep = check_limits(traj, result.vmax, result.amax)
        if not rep.ok:
            worst = None
            for key, lim, peak in (('velocity', result.vmax, rep.peak_velocity),
                                   ('acceleration', result.amax, rep.peak_acceleration)):
                if lim is None:
                    continue
                r = np.asarray(peak) / lim
                j = int(np.argmax(r))
                if worst is None or r[j] > worst[0]:
                    worst = (float(r[j]), key, j, float(peak[j]), float(lim[j]))
            ratio, key, j, peak, lim = worst
            src = getattr(ctx, 'limit_source', {}).get(key, f'limits.{key}')
            field_name = src if src.startswith('limits') else 'robot'
            where = '' if field_name.startswith('limits') else f' ({src})'
            problems.append((field_name, f'{traj.joint_names[j]} {key} peaks at {peak:.6g}, '
                                         f'over its limit {lim:.6g}{where} ({ratio:.4g}x)'))
    pos = _position_limits(ctx)
    if pos is not None and pos.shape[0] == traj.n_joints:
        from .timing import position_extremes
        lo, tlo, hi, thi = position_extremes(traj)       # exact per segment and joint
        q = np.concatenate([lo, hi])
        t = np.concatenate([tlo, thi])
        over = np.maximum(q - pos[:, 1], pos[:, 0] - q)
        if over.max() > 1e-9:
            i, j = np.unravel_index(int(np.argmax(over)), over.shape)
            problems.append(('waypoints', f'{traj.joint_names[j]} reaches {q[i, j]:.6g} at t = '
                                          f'{t[i, j]:.6g} s, outside its position limits '
                                          f'[{pos[j, 0]:.6g}, {pos[j, 1]:.6g}] '
                                          f'({_robot_name(ctx.robot)})'))
    if not problems:
        return
    if ctx.allow_violations:
        for field_name, text in problems:
            result.warnings.append(f'{field_name}: {text} (allowed by --allow-violations)')
        return
    field_name, text = problems[0]
    raise SpecError(field_name, f'{text}{hint}; give later waypoint times, omit the times so '
                                f'that the limits set them, or pass --allow-violations')


for _name, _summary in (
        ('cubic', 'cubic; via points: piecewise cubic with via_velocities'),
        ('quintic', 'quintic; via points: piecewise quintic (C2)'),
        ('sinusoidal', "the lecture's 1 - cos law (point-to-point only)"),
        ('lspb', 'linear segments with parabolic blends (cruise_velocity or limits)'),
        ('trapezoidal', 'time-optimal synchronized trapezoid under the limits'),
        ('spline', 'C2 cubic spline with clamped end velocities'),
        ('polynomial', 'one polynomial through all waypoints')):
    register_profile(_name, _plan_joint, JOINT_PROFILE_FIELDS, _summary)


# ------------------------------------------------------------------------------------------------
# planning entry point
# ------------------------------------------------------------------------------------------------

def plan_spec(spec, allow_violations=False):
    """Validate a spec (mapping, path or ``'-'``) and plan it; returns a :class:`PlanResult`.

    With limits in force (spec ``limits`` or the robot's), the trajectory is checked under exact
    or dense sampling; a violation raises :class:`SpecError` naming the joint, or becomes a
    warning in ``result.warnings`` when ``allow_violations`` is true. Never clamps. Error
    messages are single lines.
    """
    try:
        return _plan_spec(spec, allow_violations)
    except SpecError as exc:
        text = str(exc)
        if '\n' in text or '\r' in text:
            head = f'{exc.field}: ' if exc.field else ''
            rest = text[len(head):] if text.startswith(head) else text
            raise SpecError(' '.join(str(exc.field).split()), ' '.join(rest.split())) from None
        raise


def _plan_spec(spec, allow_violations):
    if not isinstance(spec, dict):
        spec = load_spec(spec)
    if 'profile' not in spec or spec['profile'] is None:
        raise SpecError('profile', f'missing; one of: {", ".join(known_profiles())}')
    profile = spec['profile']
    known = known_profiles()
    if not isinstance(profile, str) or profile not in PROFILES:
        hint = difflib.get_close_matches(str(profile), known, n=1)
        tip = f" (did you mean '{hint[0]}'?)" if hint else ''
        broken = ''.join(f' (plugin {m} failed to load: {e})' for m, e in PLUGIN_ERRORS.items())
        raise SpecError('profile', f'unknown profile {profile!r}{tip}; known profiles: '
                                   f'{", ".join(known)}{broken}')
    entry = PROFILES[profile]
    check_fields(spec, set(COMMON_FIELDS) | set(entry.fields))
    ctx = SpecContext(spec, allow_violations=allow_violations)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter('always')
            result = entry.handler(spec, ctx)
    except SpecError:
        raise
    except PlanningError as exc:
        if entry.handler is not _plan_joint:
            raise                       # plugins word their own errors
        # joint profiles validate their input first; what is left concerns the waypoints
        # (or the limits) as a whole
        raise SpecError('limits' if isinstance(exc, LimitError) else 'waypoints',
                        str(exc)) from None
    if not isinstance(result, PlanResult):
        result = PlanResult(result)
    result.warnings = (ctx.warnings + [str(w.message) for w in caught]
                       + list(result.warnings))
    return result


# ------------------------------------------------------------------------------------------------
# output
# ------------------------------------------------------------------------------------------------

def parse_times(text, field_name='--at'):
    """Parse ``"0,1.25,2.5"`` (numbers or pi expressions) into a float array."""
    parts = [p for p in str(text).replace(' ', ',').split(',') if p != '']
    if not parts:
        raise SpecError(field_name, 'expected comma-separated times, got nothing')
    return np.array([number(p, f'{field_name}[{i}]') for i, p in enumerate(parts)])


MAX_SAMPLES = 1e7
"""Largest number of uniform samples :func:`sample_times` produces (a guard against typos)."""


def sample_times(traj, at=None, rate=100.0):
    """Output times: exactly ``at`` when given, else uniform at ``rate`` Hz incl. both ends."""
    if at is not None:
        t = np.asarray(at, dtype=float).ravel()
        if t.size == 0 or not np.all(np.isfinite(t)):
            raise SpecError('--at', 'times must be finite numbers')
        return t
    if rate is None or not (math.isfinite(rate) and rate > 0):
        raise SpecError('--rate', f'must be a positive number of Hz, got {rate}')
    count = traj.duration * rate
    if count > MAX_SAMPLES:
        raise SpecError('--rate', f'{rate:g} Hz over {traj.duration:g} s would give '
                                  f'{count:.3g} samples (at most {MAX_SAMPLES:g}); lower the rate')
    return traj.times(rate)


def _extra_values(extra, t):
    out = {}
    for key, fn in (extra or {}).items():
        v = np.asarray(fn(t), dtype=float)
        out[key] = v.reshape(t.size, -1)
    return out


def _finite_samples(traj, t):
    s = traj.sample_at(t)
    for name, v in (('positions', s.q), ('velocities', s.qd), ('accelerations', s.qdd)):
        bad = ~np.isfinite(v)
        if bad.any():
            i = int(np.argwhere(bad)[0][0])
            raise SpecError('waypoints', f'the trajectory {name} are not finite at t = '
                                         f'{t[i]:g} s (numbers too extreme to represent)')
    return s


def trajectory_to_dict(traj, times, extra=None):
    """JointTrajectory-shaped dict: joint_names, duration, points with time_from_start, q, qd, qdd.

    ``times`` are on the spec's clock (the waypoint times; ``--at``/``--rate``). As in
    trajectory_msgs, ``time_from_start`` counts from the start of the trajectory:
    ``t - t0`` with t0 the first waypoint's time (negative for an ``--at`` time before it);
    ``duration`` is tf - t0. ``extra`` (name -> f(t) -> (N, k)) adds a field to every point.
    """
    t = np.asarray(times, dtype=float).ravel()
    s = _finite_samples(traj, t)
    ex = {k: v.tolist() for k, v in _extra_values(extra, t).items()}
    q, qd, qdd, tl = s.q.tolist(), s.qd.tolist(), s.qdd.tolist(), (t - traj.t0).tolist()
    points = []
    for i in range(t.size):
        p = {'time_from_start': tl[i], 'positions': q[i], 'velocities': qd[i],
             'accelerations': qdd[i]}
        for k, v in ex.items():
            p[k] = v[i]
        points.append(p)
    return {'joint_names': list(traj.joint_names), 'duration': float(traj.duration),
            'points': points}


def result_to_dict(result, times):
    """:func:`trajectory_to_dict` for a :class:`PlanResult` (includes its extra fields)."""
    return trajectory_to_dict(result.trajectory, times, result.extra)


_AXES = ('x', 'y', 'z')


def result_to_csv(result, times):
    """CSV text: header ``t,<joint>_q,<joint>_qd,<joint>_qdd,...`` (per joint), one row per time.

    ``t`` is on the spec's clock (the waypoint times), unlike JSON's ``time_from_start``.

    Extra fields follow as ``<name>_x,<name>_y,<name>_z`` (3 columns) or ``<name>_<i>``.
    """
    traj = result.trajectory
    t = np.asarray(times, dtype=float).ravel()
    s = _finite_samples(traj, t)
    n = traj.n_joints
    cols = [t[:, None]]
    header = ['t']
    block = np.stack([s.q, s.qd, s.qdd], axis=2).reshape(t.size, 3 * n)   # per joint q, qd, qdd
    cols.append(block)
    for name in traj.joint_names:
        header += [f'{name}_q', f'{name}_qd', f'{name}_qdd']
    for key, v in _extra_values(result.extra, t).items():
        k = v.shape[1]
        header += [f'{key}_{_AXES[i]}' if k == 3 else f'{key}_{i}' for i in range(k)]
        cols.append(v)
    data = np.hstack(cols)
    lines = [','.join(header)]
    lines += [','.join(map(repr, row)) for row in data.tolist()]
    return '\n'.join(lines) + '\n'
