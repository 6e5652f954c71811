# Guarded motion (lecture Fig. 5.11): slow lift-off and set-down near start and goal, fast free
# motion in between. The legs are timed by the limits, so the waypoints carry no times.
robot: lab_3dof                    # names and limits (2 rad/s, 4 rad/s^2) from the robot
profile: trapezoidal               # law of each leg: trapezoidal | cubic | quintic | sinusoidal
guarded:
  lift_off: [0.0, 0.0, 0.15]       # joint offset from the start to the lift-off point
  set_down: [0.0, 0.0, 0.15]       # joint offset from the goal to the approach point
  slow: 0.25                       # guarded legs at 25 % of the velocity/acceleration limits
waypoints:
  - {positions: [0.0, 0.5, 0.0]}
  - {positions: [1.2, -0.3, 0.0]}
