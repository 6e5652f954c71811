"""The planner node's parameters (declared with descriptors by :func:`.params.declare`): the
table its node, README and ``config/params.yaml`` follow."""

from rclpy.parameter import Parameter

from ..multipoint import METHODS as VIA_METHODS
from ..online import PROFILES
from .params import Param

# 'robot' comes first: the on-set callback checks the others against its limits
PARAMETERS = (
    Param('robot', 'lab_3dof', 'builtin robot name or robot file path (joint names and limits)',
          read_only=True),
    Param('profile', 'auto', 'goal law: ' + ' | '.join(PROFILES) + " (auto: scurve when there "
          "are jerk limits, else trapezoidal)", constraints='one of ' + ', '.join(PROFILES)),
    Param('via_method', 'cubic', 'via-point method for waypoints: ' + ' | '.join(VIA_METHODS),
          constraints='one of ' + ', '.join(VIA_METHODS)),
    Param('untimed_via_method', 'time_optimal', 'via-point method for waypoints whose times '
          'are all zero (timed from the limits): ' + ' | '.join(VIA_METHODS),
          constraints='one of ' + ', '.join(VIA_METHODS)),
    Param('velocity_scale', 1.0, 'fraction of the velocity limits used for planning',
          range=(0.001, 1.0)),
    Param('acceleration_scale', 1.0, 'fraction of the acceleration limits used for planning',
          range=(0.001, 1.0)),
    Param('max_velocity', Parameter.Type.DOUBLE_ARRAY, "per-joint velocity limits (robot "
          "order, at most the robot's); unset = the robot file's"),
    Param('max_acceleration', Parameter.Type.DOUBLE_ARRAY, "per-joint acceleration limits "
          "(robot order, at most the robot's); unset = the robot file's"),
    Param('max_jerk', Parameter.Type.DOUBLE_ARRAY, 'per-joint jerk limits, as max_velocity'),
    Param('jerk_scale', 1.0, 'fraction of the jerk limits used for planning', range=(0.001, 1.0)),
    Param('sample_rate', 100.0, 'Hz of the samples on planned_trajectory', range=(1.0, 10000.0)),
    Param('command_rate', 200.0, 'Hz of the setpoint stream on joint_command',
          range=(1.0, 2000.0)),
    Param('max_points', 1000, 'largest number of points accepted on waypoints',
          range=(1, 1000000)),
    Param('joint_states_timeout', 0.5, 's; no plan without joint_states newer than this',
          range=(0.001, 3600.0)),
    Param('joint_states_margin', 0.05, 'joint_states: positions beyond the limits by more than '
          'this, or steps further than the velocity limits allow plus this, are refused '
          '(a step that the next samples confirm is a restart)', range=(0.0, 10.0),
          read_only=True),
    Param('rest_velocity', 1e-3, 'idle start: measured |qd| at or below this on every joint '
          'counts as rest (v0 = 0; the arm settles to numerical noise, not to exactly zero)',
          range=(0.0, 1.0)),
    Param('start_tolerance', 0.05, 'largest distance of a waypoints point at t=0 from the start '
          'state', range=(0.0, 10.0)),
    Param('execution', 'action', "how plans reach the arm: 'action' (FollowJointTrajectory "
          "goal), 'topic' (<controller>/joint_trajectory), 'stream' (joint_command setpoints)",
          read_only=True, constraints='one of ' + ', '.join(('action', 'topic', 'stream'))),
    Param('controller', 'sim_arm', 'namespace of the joint trajectory controller: its '
          'follow_joint_trajectory, joint_trajectory and controller_state', read_only=True),
    Param('realtime_priority', 0, 'SCHED_FIFO priority of the joint_command thread (execution: '
          'stream; Linux, needs the privilege); 0 = normal scheduling', read_only=True,
          range=(0, 99)),
    Param('switch_lead', 0.05, 's from planning to the plan\'s start time (header stamp): the '
          'time the trajectory has to reach the controller', range=(0.0, 1.0)),
)
EXECUTION_MODES = ('action', 'topic', 'stream')
