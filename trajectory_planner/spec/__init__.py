"""Plan specs: a YAML/JSON mapping -> validated request -> :class:`~.trajectory.Trajectory`.

A spec names a ``profile`` (see :data:`~.registry.PROFILES`) and that profile's fields:
``waypoints`` for the joint-space profiles, a start configuration and a path for the task-space
ones. :func:`plan_spec` validates and plans it; a bad field raises
:class:`~trajectory_planner.errors.SpecError` whose message starts with the field path.

Modules: :mod:`.parse` (loading, field checks, waypoints, the handler context), :mod:`.joint`,
:mod:`.task` and :mod:`.fourier` (the profile handlers), :mod:`.registry` (the profile table and
:func:`plan_spec`), :mod:`.output` (sample times, JSON and CSV output).
"""

from ..limits import number, vector
from .joint import (
    JointRequest,
    check_finite,
    enforce_limits,
    parse_joint_request,
    plan_joint_request,
)
from .output import (
    MAX_SAMPLES,
    finite_samples,
    parse_times,
    result_to_csv,
    result_to_dict,
    sample_times,
    trajectory_to_dict,
)
from .parse import (
    PlanResult,
    SpecContext,
    Waypoints,
    check_fields,
    choice,
    load_spec,
    mapping,
    parse_spec_text,
    parse_waypoints,
)
from .registry import COMMON_FIELDS, PROFILES, ProfileEntry, known_profiles, plan_spec

__all__ = [
    'PROFILES', 'COMMON_FIELDS', 'MAX_SAMPLES', 'PlanResult', 'ProfileEntry', 'SpecContext',
    'Waypoints', 'JointRequest', 'known_profiles', 'load_spec', 'parse_spec_text', 'plan_spec',
    'parse_joint_request', 'plan_joint_request', 'enforce_limits', 'check_finite',
    'sample_times', 'finite_samples', 'parse_times', 'result_to_dict', 'trajectory_to_dict',
    'result_to_csv',
    'number', 'vector', 'mapping', 'choice', 'check_fields', 'parse_waypoints',
]
