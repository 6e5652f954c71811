"""The table of plan-spec profiles and :func:`plan_spec`, which dispatches a spec through it.

:data:`PROFILES` names every profile with its handler ``handler(spec, ctx) -> PlanResult``, the
top-level fields it accepts besides :data:`COMMON_FIELDS` and a one-line summary. The table is
written out here and nowhere else: adding a profile means adding a row.
"""

import difflib
import warnings
from dataclasses import dataclass

from ..errors import SpecError
from ..inputs import MAX_ECHO, shorten
from .fourier import FOURIER_FIELDS, plan_fourier
from .joint import JOINT_PROFILE_FIELDS, plan_joint
from .parse import PlanResult, SpecContext, check_fields, load_spec
from .task import (
    TIMING_FIELDS,
    plan_circle,
    plan_cubic_path,
    plan_line,
    plan_sinusoid_path,
)

__all__ = ['ProfileEntry', 'PROFILES', 'COMMON_FIELDS', 'known_profiles', 'plan_spec']


@dataclass(frozen=True)
class ProfileEntry:
    """A profile: ``handler(spec, ctx) -> PlanResult``, its own top-level fields, a summary."""

    handler: object
    fields: tuple
    summary: str = ''


COMMON_FIELDS = ('profile', 'robot', 'joint_names', 'limits')
"""Top-level fields every profile accepts."""

PROFILES = {
    # joint space: waypoints in joint coordinates
    'cubic': ProfileEntry(plan_joint, JOINT_PROFILE_FIELDS,
                          'cubic; via points: piecewise cubic with via_velocities'),
    'quintic': ProfileEntry(plan_joint, JOINT_PROFILE_FIELDS,
                            'quintic; via points: piecewise quintic (C2)'),
    'sinusoidal': ProfileEntry(plan_joint, JOINT_PROFILE_FIELDS,
                               "the lecture's 1 - cos law (point-to-point only)"),
    'lspb': ProfileEntry(plan_joint, JOINT_PROFILE_FIELDS,
                         'linear segments with parabolic blends (cruise_velocity or limits)'),
    'trapezoidal': ProfileEntry(plan_joint, JOINT_PROFILE_FIELDS,
                                'time-optimal synchronized trapezoid under the limits'),
    'spline': ProfileEntry(plan_joint, JOINT_PROFILE_FIELDS,
                           'C2 cubic spline with clamped end velocities'),
    'polynomial': ProfileEntry(plan_joint, JOINT_PROFILE_FIELDS,
                               'one polynomial through all waypoints'),
    'scurve': ProfileEntry(plan_joint, JOINT_PROFILE_FIELDS,
                           'time-optimal jerk-limited S-curve (velocity, acceleration and jerk '
                           'limits); via points: jerk-limited, C2'),
    # task space: an end-effector path from FK(start), mapped to joint space
    'line': ProfileEntry(plan_line, TIMING_FIELDS + ('goal',),
                         'straight EE line from FK(start) to goal'),
    'circle': ProfileEntry(plan_circle, TIMING_FIELDS + ('center', 'normal', 'radius', 'turns',
                                                         'angle', 'via', 'goal'),
                           'EE circle/arc through FK(start) about center'),
    'sinusoid_path': ProfileEntry(plan_sinusoid_path,
                                  TIMING_FIELDS + ('amplitude', 'half_periods'),
                                  "the lecture's parametric x/y path p0 + A (1 - cos(pi k u))/2"),
    'cubic_path': ProfileEntry(plan_cubic_path,
                               TIMING_FIELDS + ('x0', 'y0', 'xf', 'yf', 'slope0', 'slopef'),
                               "the lecture's cubic path y(x) from end points and slopes"),
    # sampled data
    'fourier': ProfileEntry(plan_fourier, FOURIER_FIELDS,
                            'truncated Fourier series fitted to sampled joint data, regenerated'),
}
"""Profile name -> :class:`ProfileEntry`, every profile a spec can name."""


def known_profiles():
    """Sorted names of the profiles in :data:`PROFILES`."""
    return sorted(PROFILES)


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
    known = known_profiles()
    if 'profile' not in spec or spec['profile'] is None:
        raise SpecError('profile', f'missing; one of: {", ".join(known)}')
    profile = spec['profile']
    if not isinstance(profile, str) or profile not in PROFILES:
        hint = difflib.get_close_matches(profile, known, n=1) if isinstance(profile, str) and \
            len(profile) <= MAX_ECHO else []
        tip = f" (did you mean '{hint[0]}'?)" if hint else ''
        raise SpecError('profile', f'unknown profile {shorten(profile)}{tip}; known profiles: '
                                   f'{", ".join(known)}')
    entry = PROFILES[profile]
    check_fields(spec, set(COMMON_FIELDS) | set(entry.fields))
    ctx = SpecContext(spec, allow_violations=allow_violations)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        result = entry.handler(spec, ctx)
    if not isinstance(result, PlanResult):
        result = PlanResult(result)
    result.warnings = (ctx.warnings + [str(w.message) for w in caught]
                       + list(result.warnings))
    return result
