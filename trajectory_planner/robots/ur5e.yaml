# Builtin `ur5e`: the URDF chain base_link -> tool0 of ur5e.urdf (see the comment there), plus
# acceleration and jerk limits, which URDF cannot hold. These are CHOSEN planning values (rad/s^2,
# rad/s^3), not manufacturer data. Jerk follows the rule of every builtin robot (see
# lab_3dof.yaml): 10 x the acceleration limit, per second, so that a joint reaches its
# acceleration limit in 0.1 s; the rest-to-rest S-curve is then 12 % slower than the trapezoid
# over 1 rad on the first three joints, 6 % over 3 rad.
name: ur5e
urdf: ur5e.urdf
base_link: base_link
tip_link: tool0
limits:
  acceleration: [5.0, 5.0, 5.0, 8.0, 8.0, 8.0]
  jerk: [50.0, 50.0, 50.0, 80.0, 80.0, 80.0]
