# Two flexible links whose tip follows a straight line in the plane (issue 15, the tip-path task): the arm
# of robots/two_link_large.yaml (two 0.75 m System I links on a pivot hub and an elbow motor, large-motion
# plant). TASK: from the straight arm, a 1 s joint-space approach to the configuration that puts the tip at
# (1.2, 0.3) m (elbow up), then the tip runs 0.5 m along a straight line to (0.9, 0.7) m in 3 s, rest to
# rest (septic). The joints' desired angles, rates and higher derivatives come from the rigid arm's inverse
# kinematics (vdcgraph/control/tip_path.py); the chain law of docs/theory.md section 6b follows them.
# The run reports the tip error in the plane (tip_error).
# Format: docs/format.md.   Run: vdcgraph simulate robots/two_link_large_path.yaml
schema_version: 1
name: two_link_large_path
description: "Two flexible 0.75 m links (System I), the tip along a 0.5 m straight line in 3 s by VDC (large motion)"

subsystems:
  hub:
    type: base
    actuation: pivot     # the shoulder motor: moment only, the pin holds the base at the origin
    k_mB: 2.5            # [N m s]  as robots/rotary_large.yaml
  link1:
    type: flexible_link
    rho: 0.95            # [kg/m]   System I
    EI: 500              # [N m^2]  System I
    length: 0.75         # [m]      half of System I
    sections: 50         # (series: unused)
    k_v: 0
  elbow:
    type: revolute_joint
    k_q: 0.5             # [N m s/rad]
    lambda_q: 5.0        # [1/s]
    damper: {type: filtered, order: 4, cutoff: 10.0}
  link2:
    type: flexible_link
    rho: 0.95
    EI: 500
    length: 0.75
    sections: 50
    k_v: 0
  tip:
    type: end_effector
    lambda_f: 5          # [1/s]  as robots/rotary_large.yaml
    lambda_m: 5          # [1/s]

connections:
  - [hub.T, link1.B]
  - [link1.T, elbow.B]
  - [elbow.T, link2.B]
  - [link2.T, tip.B]

task:
  end_effector: tip
  path:
    approach: 1.0                          # [s]  joint space, from the straight arm to the first waypoint
    elbow: up                              # the elbow angle > 0
    waypoints: [[1.2, 0.3], [0.9, 0.7]]    # [m]  the tip (x, y): a 0.5 m straight line
    durations: [3.0]                       # [s]  septic rest to rest

controller:
  type: vdc
  propagation: series
  series_order: 2
  jet_cutoff: 10.0                   # [Hz]
  base_force_law: velocity
  base_damper: {type: filtered, order: 4, cutoff: 10.0}

plant:
  model: large_motion
  elements: 20           # Hermite elements per link
  link_modes: 8          # clamped-free modes kept per link
  substeps: 4            # integrator substeps per 1 ms (modal_hold, the default)
  centrifugal_stiffening: true
  zeta: 0.002

simulation:
  dt: 1e-3               # [s]
  duration: 9.5          # [s]  the path ends at 4 s
