# The via points of via_spline_limits.yaml, jerk-limited (C2, |jerk| <= the limit) and without
# stopping at them: the planner chooses the via velocities and accelerations and the times.
joint_names: [joint1, joint2, joint3]
profile: scurve
limits: {velocity: [1.0, 1.0, 1.5], acceleration: [2.0, 2.0, 3.0], jerk: [20.0, 20.0, 30.0]}
waypoints:
  - {positions: [0.0, 0.0, 0.0]}
  - {positions: [0.6, -0.4, 0.3]}
  - {positions: [1.2, 0.2, -0.2]}
  - {positions: [0.4, 0.8, 0.5]}
  - {positions: [0.0, 0.0, 0.0]}
