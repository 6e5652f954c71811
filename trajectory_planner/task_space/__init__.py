"""Task-space (Cartesian) motion: end-effector paths, time laws on their parameter, and the mapping
to joint space.

A *path* p(s) (:mod:`.paths`) is timed by a *law* s(t) (:mod:`.time_laws`, time-optimal in
:mod:`.topp`); along the path the EE velocity is p'(s) sd and the acceleration
p''(s) sd^2 + p'(s) sdd. :func:`plan_path` (:mod:`.plan`) solves the IK along the timed path
(:mod:`.ik_path`) and builds the joint trajectory (:mod:`.joint_map`); :mod:`.goals` plans from
end-effector goals.
"""

from .goals import lab_circle_plan, plan_ee_goal, plan_ee_path
from .ik_path import ORIENTATIONS, controlled_rows
from .joint_map import quintic_hermite
from .paths import (
    CirclePath,
    CubicPath,
    LinePath,
    SinusoidPath,
    SplinePath,
    circle_angle,
    cubic_path_coefficients,
    fit_circle,
)
from .plan import TaskPlan, plan_path
from .time_laws import LAB_CIRCLE, TIME_LAWS, lab_circle_law, lspb_switch_times, make_time_law
from .topp import time_optimal_law
from .values import _fmt

__all__ = [
    'LinePath', 'CirclePath', 'SinusoidPath', 'CubicPath', 'SplinePath', 'cubic_path_coefficients',
    'fit_circle', 'circle_angle',
    'TIME_LAWS', 'make_time_law', 'time_optimal_law', 'lspb_switch_times', 'lab_circle_law',
    'LAB_CIRCLE', 'lab_circle_plan', 'quintic_hermite',
    'TaskPlan', 'plan_path', 'plan_ee_goal', 'plan_ee_path', 'controlled_rows', 'ORIENTATIONS',
    '_fmt',
]
