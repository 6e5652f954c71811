# Via points without times: a C2 cubic spline whose segment times are the shortest that keep
# every joint within its limits (all joints share the times, so they stay synchronized).
joint_names: [joint1, joint2, joint3]
profile: spline
limits: {velocity: [1.0, 1.0, 1.5], acceleration: [2.0, 2.0, 3.0]}
waypoints:
  - {positions: [0.0, 0.0, 0.0]}
  - {positions: [0.6, -0.4, 0.3]}
  - {positions: [1.2, 0.2, -0.2]}
  - {positions: [0.4, 0.8, 0.5]}
  - {positions: [0.0, 0.0, 0.0]}
