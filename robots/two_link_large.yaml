# Two flexible links turned through large angles by VDC (issue 15): two 0.75 m links of the seed paper's
# System I material (rho 0.95 kg/m, EI 500 N m^2), the shoulder a motor hub at a pivot, a motor at the
# elbow, under the large-motion plant (every frame turns; docs/large_motion.md). The controller is the chain
# law of docs/theory.md section 6b: each link's law in the frame of the desired (rigid) arm, the frame's
# motion as inertial loading, wrenches and motion mapped between frames through the joint angle.
# TASK: joint space, shoulder and elbow each from 0 to 1 rad rest to rest (septic) in 3 s; the end effector
# keeps the tip on the desired rigid arm's tip. The hub's required angle is released (set by the tip task
# through the links' fields).
# The run reports the tip error in the plane (tip_error).
# Format: docs/format.md.   Run: vdcgraph simulate robots/two_link_large.yaml
schema_version: 1
name: two_link_large
description: "Two flexible 0.75 m links (System I), shoulder and elbow each turned by 1 rad in 3 s by VDC (large motion)"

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
  # The shoulder's desired angle theta_d is read off the tip task, y_d = (l1 + l2) theta_d + l2 q_d (the
  # rigid arm's tip to first order, as rotary_large's arc length l theta_d): 1.5 x 1 rad + 0.75 x 1 rad.
  trajectory: {type: rest_to_rest, distance: 2.25, duration: 3.0, start: 0.0}   # [m], [s], [s]
  joints:
    elbow: {type: rest_to_rest, distance: 1.0, duration: 3.0, start: 0.0}     # [rad], [s], [s] septic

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
  substeps: 4            # integrator steps per 1 ms (integrator: modal_hold, the default; docs/large_motion.md)
  centrifugal_stiffening: true
  zeta: 0.002

simulation:
  dt: 1e-3               # [s]
  duration: 9.0          # [s]
