# The lab's three end-effector circles (Task C), as fast as the robot's joint limits allow:
# the IK samples of the circle are timed by the fastest motion along them (exact joint limits).
robot: lab_3dof
profile: circle
center: [0.55, -0.48, 0.0]     # the circle passes through FK(start.positions)
normal: [0, 0, 1]
turns: 3
time_law: time_optimal
start: {positions: [0.0, 1.2, 0.3]}
