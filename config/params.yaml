# One parameter file for the whole graph (planner, sim_arm, kinematics, recorder, replay).
# Used by `trajectory-planner demo`, the tests and launch/trajectory_planner.launch.py; pass it
# to a single node with `--ros-args --params-file config/params.yaml`.
/**:
  ros__parameters:
    robot: lab_3dof              # builtin robot (or a robot file path): joint names and limits

planner:
  ros__parameters:
    # profile (default auto): the goal law, auto = scurve (time-optimal, jerk-limited, C2) when
    #   the robot has jerk limits (the builtin ones do), else trapezoidal (time-optimal) |
    #   scurve | trapezoidal | quintic (C2) | cubic. max_jerk / jerk_scale (default 1.0): as
    #   max_velocity / velocity_scale below.
    # via_method (default cubic): timed waypoints: cubic (heuristic via velocities, the lab's
    #   Task B) | scurve (jerk-limited, C2) | spline (C2) | quintic | polynomial | lspb.
    # Both not set here, so that `-p` can override them (see execution below).
    untimed_via_method: time_optimal  # waypoints with all times 0: the fastest motion along
                                      #   the path through them (or any via_method value)
    velocity_scale: 0.9          # fraction of the robot's velocity limits used for planning:
                                 #   headroom for sim_arm's tracking feedback (cf. MoveIt's
                                 #   scaling factors); 1.0 plans exactly at the limits
    acceleration_scale: 0.9      # fraction of the robot's acceleration limits (same reason)
    sample_rate: 100.0           # Hz of planned_trajectory samples
    command_rate: 200.0          # Hz of the joint_command setpoint stream
    max_points: 1000             # waypoints messages with more points are rejected
    joint_states_timeout: 0.5    # s: no plan without joint_states newer than this
    rest_velocity: 0.001         # rad/s: idle start with every |qd| below this = from rest
    start_tolerance: 0.05        # rad: a waypoint at t=0 must be this close to the start state
    # execution (default action): plans go to sim_arm/follow_joint_trajectory as
    #   FollowJointTrajectory goals | topic (sim_arm/joint_trajectory) | stream (joint_command
    #   setpoints at command_rate). switch_lead (default 0.05 s): a new plan starts this long
    #   after it is made (its header stamp). Not set here so that `-p` can override them (a
    #   node's entry in this file wins over `-p`).

sim_arm:
  ros__parameters:
    control_rate: 1000.0         # Hz integration / tracking-control loop
    publish_rate: 100.0          # Hz joint_states
    kp: [400.0]                  # 1/s^2, qdd = qdd_d + kv (qd_d - qd) + kp (q_d - q)
    kv: [40.0]                   # 1/s
    command_timeout: 0.5         # s without joint_command -> decelerate to rest
    state_publish_rate: 50.0     # Hz ~/controller_state (reference, feedback, error, output)
    action_monitor_rate: 20.0    # Hz follow_joint_trajectory feedback
    path_tolerance: [0.0]        # rad per joint (or one for all) while a goal runs; 0 = unchecked
    goal_tolerance: [0.01]       # rad per joint at the end for SUCCEEDED
    stopped_velocity_tolerance: [0.05]   # rad/s per joint at the end for SUCCEEDED
    goal_time: 1.0               # s after the end to get within goal_tolerance (0 = no limit)

kinematics:
  ros__parameters:
    base_frame: base_link        # frame_id of ee_pose and robot_markers
    manipulability_threshold: 0.01   # WARN on /diagnostics below this (singularity)
    marker_rate: 30.0            # Hz of robot_markers (Foxglove 3D panel)
    trail_length: 500            # end-effector trail points in robot_markers

recorder:
  ros__parameters:
    topics: [joint_states, joint_command, planned_trajectory, goal, waypoints, ee_pose,
             jacobian, robot_markers, robot_description, /tf, /tf_static, /diagnostics,
             sim_arm/controller_state]
    compression: zstd
    flush_interval: 1.0
