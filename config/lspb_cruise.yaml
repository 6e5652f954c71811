# The lecture's LSPB: cruise velocity V and duration given, blend time tb = (q0 - qf + V tf) / V.
# Feasible when |qf - q0| / tf < V <= 2 |qf - q0| / tf (here 0.5 < V <= 1 for joint1).
joint_names: [joint1, joint2]
profile: lspb
cruise_velocity: [0.75, 0.3]     # rad/s per joint
waypoints:
  - {time: 0.0, positions: [0.0, 0.0]}
  - {time: 2.0, positions: [1.0, -0.4]}
