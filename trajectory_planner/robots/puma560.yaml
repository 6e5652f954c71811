# Unimation PUMA 560, standard DH with the published kinematic parameters as in Peter Corke's
# Robotics Toolbox model (rtb.models.DH.Puma560), so that benchmarks compare like with like:
#   d1 = 26.45 in = 0.67183 m (mounting surface to shoulder axis), a2 = 0.4318, d3 = 0.15005,
#   a3 = 0.0203, d4 = 0.4318; alpha = pi/2, 0, -pi/2, pi/2, -pi/2, 0. No tool offset.
# Position limits: the same model's qlim (degrees: +-160, -45..225, -225..45, -110..170,
# +-100, +-266). Velocity and acceleration limits are NOT published there; the values below are
# chosen, conservative figures for planning (rad/s, rad/s^2). Jerk limits are chosen by the rule
# of every builtin robot (see lab_3dof.yaml): 10 x the acceleration limit, per second (rad/s^3),
# so that a joint reaches its acceleration limit in 0.1 s; the rest-to-rest S-curve is then 10 %
# slower than the trapezoid over 1 rad on joints 1-3 (13 % on joints 4-6), 5 % (7 %) over 3 rad.
name: puma560
convention: standard
joints:
  - {name: joint1, theta_offset: 0.0, d: 0.67183, a: 0.0, alpha: 1.5707963267948966,
     limits: {position: [-2.792526803190927, 2.792526803190927], velocity: 2.0,
              acceleration: 4.0, jerk: 40.0}}
  - {name: joint2, theta_offset: 0.0, d: 0.0, a: 0.4318, alpha: 0.0,
     limits: {position: [-0.7853981633974483, 3.9269908169872414], velocity: 2.0,
              acceleration: 4.0, jerk: 40.0}}
  - {name: joint3, theta_offset: 0.0, d: 0.15005, a: 0.0203, alpha: -1.5707963267948966,
     limits: {position: [-3.9269908169872414, 0.7853981633974483], velocity: 2.0,
              acceleration: 4.0, jerk: 40.0}}
  - {name: joint4, theta_offset: 0.0, d: 0.4318, a: 0.0, alpha: 1.5707963267948966,
     limits: {position: [-1.9198621771937625, 2.9670597283903604], velocity: 3.0,
              acceleration: 6.0, jerk: 60.0}}
  - {name: joint5, theta_offset: 0.0, d: 0.0, a: 0.0, alpha: -1.5707963267948966,
     limits: {position: [-1.7453292519943295, 1.7453292519943295], velocity: 3.0,
              acceleration: 6.0, jerk: 60.0}}
  - {name: joint6, theta_offset: 0.0, d: 0.0, a: 0.0, alpha: 0.0,
     limits: {position: [-4.642575810304916, 4.642575810304916], velocity: 3.0,
              acceleration: 6.0, jerk: 60.0}}
tool: {alpha: 0.0, a: 0.0, d: 0.0, theta: 0.0}
