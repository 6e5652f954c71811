"""trajectory_planner: smooth, limit-respecting joint trajectories for ROS 2 Jazzy.

The public API (ROS-free; the nodes live in ``trajectory_planner.ros``)::

    from trajectory_planner import trapezoidal, plan_via, check_limits, load_robot

Point-to-point laws (:mod:`.profiles`), via points (:mod:`.multipoint`), limits and exact peaks
(:mod:`.limits`, :mod:`.peaks`), timing (:mod:`.timing`), plans from a moving state
(:mod:`.online`), kinematics (:mod:`.kinematics`), task-space paths (:mod:`.task_space`) and plan
specs (:mod:`.spec`). Conventions: times in s, positions in rad (m for prismatic joints), arrays
(N samples, n joints); argument order start, goal, times, limits (``q0, qf, t0, tf, vmax, amax``).
"""

import importlib

# Loaded on first use (PEP 562), so that ``import trajectory_planner.bag`` or a node does not pay
# for scipy and the whole library: name -> the module that defines it.
_HOMES = {
    'errors': ('BagError', 'InfeasibleError', 'KinematicsError', 'LimitError', 'PlanningError',
               'SpecError'),
    'kinematics': ('IKResult', 'Robot', 'Singularity', 'load_robot'),
    'limits': ('JointLimits', 'LimitReport', 'check_limits', 'check_position_limits'),
    'multipoint': ('cubic_spline', 'lspb_via', 'piecewise_cubic', 'piecewise_quintic', 'plan_via',
                   'polynomial'),
    'online': ('brake_from_state', 'plan_goal', 'via_from_state'),
    'peaks': ('peak_abs', 'position_extremes'),
    'profiles': ('ScurveBatch', 'TrapezoidBatch', 'brake', 'cubic', 'guarded', 'lspb', 'quintic',
                 'scurve', 'scurve_batch', 'scurve_from_state', 'scurve_min_times', 'sinusoidal',
                 'trapezoid_batch', 'trapezoid_from_state', 'trapezoid_min_times', 'trapezoidal'),
    'spec': ('load_spec', 'plan_spec'),
    'task_space': ('CirclePath', 'LinePath', 'TaskPlan', 'plan_ee_goal', 'plan_ee_path',
                   'plan_path'),
    'timing': ('min_time_cubic', 'min_times_rest_to_rest', 'stretch_to_limits', 'time_scale'),
    'trajectory': ('Trajectory', 'concatenate'),
}
_WHERE = {name: module for module, names in _HOMES.items() for name in names}

__version__ = '0.1.0'

__all__ = [
    # results and errors
    'Trajectory', 'concatenate', 'JointLimits', 'LimitReport', 'TrapezoidBatch', 'ScurveBatch',
    'TaskPlan',
    'IKResult', 'Singularity', 'PlanningError', 'InfeasibleError', 'LimitError', 'SpecError',
    'KinematicsError', 'BagError',
    # point to point
    'cubic', 'quintic', 'sinusoidal', 'lspb', 'trapezoidal', 'trapezoid_from_state',
    'trapezoid_batch', 'trapezoid_min_times', 'brake', 'guarded', 'scurve', 'scurve_from_state',
    'scurve_batch', 'scurve_min_times',
    # via points
    'polynomial', 'piecewise_cubic', 'cubic_spline', 'piecewise_quintic', 'lspb_via', 'plan_via',
    # limits, peaks, timing
    'check_limits', 'check_position_limits', 'peak_abs', 'position_extremes', 'min_time_cubic',
    'min_times_rest_to_rest', 'stretch_to_limits', 'time_scale',
    # from a state (the planner node's laws)
    'plan_goal', 'via_from_state', 'brake_from_state',
    # kinematics and task space
    'Robot', 'load_robot', 'LinePath', 'CirclePath', 'plan_path', 'plan_ee_goal', 'plan_ee_path',
    # plan specs
    'load_spec', 'plan_spec',
]


def __getattr__(name):
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    value = getattr(importlib.import_module(f'.{module}', __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
