# Builtin `ur5e`: the URDF chain base_link -> tool0 of ur5e.urdf (see the comment there), plus
# acceleration limits, which URDF cannot hold. These are CHOSEN planning values (rad/s^2), not
# manufacturer data.
name: ur5e
urdf: ur5e.urdf
base_link: base_link
tip_link: tool0
limits:
  acceleration: [5.0, 5.0, 5.0, 8.0, 8.0, 8.0]
