# The goal of limits_goal.yaml, jerk-limited: the time-optimal S-curve (acceleration ramps at
# the jerk limit, never steps), all joints synchronized. Compare with limits_goal.yaml (the
# trapezoid, 2.07 s; this one takes 2.17 s) and with `profile: trapezoidal` here, which
# `limits.jerk` refuses: the trapezoid's acceleration steps are an infinite jerk.
joint_names: [joint1, joint2, joint3]
profile: scurve
limits:
  velocity: [1.0, 0.8, 1.5]        # rad/s per joint
  acceleration: 2.0                # rad/s^2, one value for all joints
  jerk: 20.0                       # rad/s^3 (10 x the acceleration: amax reached in 0.1 s)
waypoints:
  - {positions: [0, 0, 0]}
  - {positions: [-pi/2, pi/4, 0.5]}
