# The lab's planar 3-joint arm: modified DH (Craig) exactly as the lab report's Table 1,
#   i  alpha_{i-1}  a_{i-1}  d_i  theta_i
#   1  0            0        0    q1
#   2  180 deg      L1       0    q2
#   3  0            L2       0    q3
#   E  0            L3       0    0
# The lab does not give the link lengths; this file CHOOSES L1 = 0.5 m, L2 = 0.4 m, L3 = 0.2 m.
# All three joint axes are parallel to the base z axis (joints 2 and 3 point along -z because of
# the 180 deg twist), so the tool moves in the base xy plane with
#   x = L1 cos q1 + L2 cos(q1 - q2) + L3 cos(q1 - q2 - q3),   phi = q1 - q2 - q3 (and y with sin).
# Limits are chosen too (not from the lab): +-pi rad, 2 rad/s, 4 rad/s^2 on every joint, and a
# jerk limit of 40 rad/s^3 = 10 x the acceleration limit (per second), the rule of every builtin
# robot: a joint reaches its acceleration limit from zero in amax/jmax = 0.1 s. The rest-to-rest
# S-curve is then 10 % slower than the trapezoid over a 1 rad move, 5 % over 3 rad (22 % over
# 0.25 rad) -- the price of never stepping the acceleration (5 x: 22 % at 1 rad; 20 x: 5 %).
name: lab_3dof
convention: modified
joints:
  - {name: joint1, alpha: 0.0, a: 0.0, d: 0.0, theta_offset: 0.0,
     limits: {position: [-3.14159265358979, 3.14159265358979], velocity: 2.0, acceleration: 4.0,
              jerk: 40.0}}
  - {name: joint2, alpha: 3.14159265358979, a: 0.5, d: 0.0,
     limits: {position: [-3.14159265358979, 3.14159265358979], velocity: 2.0, acceleration: 4.0,
              jerk: 40.0}}
  - {name: joint3, alpha: 0.0, a: 0.4, d: 0.0,
     limits: {position: [-3.14159265358979, 3.14159265358979], velocity: 2.0, acceleration: 4.0,
              jerk: 40.0}}
tool: {alpha: 0.0, a: 0.2, d: 0.0, theta: 0.0}
