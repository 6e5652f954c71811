# A goal without times: the planner picks the shortest motion that keeps every joint within
# the velocity and acceleration limits, all joints synchronized (time-optimal trapezoid).
joint_names: [joint1, joint2, joint3]
profile: trapezoidal
limits:
  velocity: [1.0, 0.8, 1.5]        # rad/s per joint
  acceleration: 2.0                # rad/s^2, one value for all joints
waypoints:
  - {positions: [0, 0, 0]}
  - {positions: [-pi/2, pi/4, 0.5]}
