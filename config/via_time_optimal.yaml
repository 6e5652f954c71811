# The via points of via_spline_limits.yaml, timed by the fastest motion along the C2 path through
# them: every joint within its limits everywhere (exact peaks), no knot times to choose.
joint_names: [joint1, joint2, joint3]
profile: spline
timing: optimal
limits: {velocity: [1.0, 1.0, 1.5], acceleration: [2.0, 2.0, 3.0]}
waypoints:
  - {positions: [0.0, 0.0, 0.0]}
  - {positions: [0.6, -0.4, 0.3]}
  - {positions: [1.2, 0.2, -0.2]}
  - {positions: [0.4, 0.8, 0.5]}
  - {positions: [0.0, 0.0, 0.0]}
