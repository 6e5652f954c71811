# The lab's Task B: joint space, 3 joints, via point q_b at 2.5 s, piecewise cubic with the
# heuristic via velocities (mean of adjacent slopes, zero where a joint turns or rests).
# Numbers may be written as expressions over pi.
joint_names: [joint1, joint2, joint3]
profile: cubic
via_velocities: heuristic
waypoints:
  - {time: 0.0, positions: [0, 0, 0], velocities: [0, 0, 0]}        # q_a
  - {time: 2.5, positions: [-pi/4, pi/2, 0]}                         # q_b (via point)
  - {time: 5.0, positions: [-pi/2, pi/4, 0], velocities: [0, 0, 0]}  # q_c
