# A flexible link turned through a quarter turn by VDC: the seed paper's System I link (rho 0.95 kg/m,
# EI 500 N m^2, l 1.5 m) on a motor hub at a fixed pivot, under the large-motion plant (its frame turns
# through pi/2; docs/large_motion.md). The controller is the large-motion law of docs/theory.md section 6b:
# the link's law in its turning body frame, the frame's required angular acceleration as inertial loading.
# TASK: the tip's arc length along its circle about the pivot, l theta_d(t): theta_d from 0 to pi/2 rest to
# rest in 2 s, i.e. 1.5 m x pi/2 = 2.356194490 m. The run reports the tip error in the plane (tip_error).
# Format: docs/format.md.   Run: vdcgraph simulate robots/rotary_large.yaml
schema_version: 1
name: rotary_large
description: "System I link on a motor hub at a pivot, turned by pi/2 in 2 s by VDC (large motion)"

subsystems:
  hub:
    type: base
    actuation: pivot     # moment only: the pin holds the base at the origin
    k_mB: 2.5            # [N m s]  as robots/rotary_arm.yaml (Table 1's System I)
  link:
    type: flexible_link
    rho: 0.95            # [kg/m]   System I
    EI: 500              # [N m^2]  System I
    length: 1.5          # [m]      System I
    sections: 100        # controller sections N
    k_v: 0               # [N s/m^2]
  tip:
    type: end_effector
    lambda_f: 5          # [1/s]  rotary_arm's 0.1 settles too slowly for this move (theory 6b)
    lambda_m: 5          # [1/s]

connections:
  - [hub.T, link.B]
  - [link.T, tip.B]

task:
  end_effector: tip
  trajectory: {type: rest_to_rest, distance: 2.356194490, duration: 2.0, start: 0.0}  # l pi/2 [m]

controller:
  type: vdc
  propagation: series
  series_order: 2
  jet_cutoff: 10.0                   # [Hz]  (certified: vdcgraph stability of the small-motion model)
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
  duration: 8.0          # [s]
