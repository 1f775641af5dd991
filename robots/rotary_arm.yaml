# The classical rotary flexible arm: a motor hub on a fixed pivot (y(0) = 0, moment actuated) driving one
# flexible link (System I material) with an end effector at its free tip. docs/theory.md section 4: the pivot
# constrains the base displacement, so the controller releases the corresponding required tip value.
# TASK: a hub rotation by 0.1 rad. The task section names tip motions only, so it is written as the tip
# displacement of a rigid rotation: 0.1 rad x 1.5 m = 0.15 m (rest to rest in 5 s).
# Format: docs/format.md.   Check: vdcgraph validate robots/rotary_arm.yaml; vdcgraph stability ...
schema_version: 1
name: rotary_arm
description: "Motor hub on a fixed pivot driving one flexible link (System I material)"

subsystems:
  hub:
    type: base
    actuation: pivot     # moment only, y(0) = 0
    k_mB: 2.5           # [N m s]      Table 1's System I (certified with `vdcgraph stability`)
  link:
    type: flexible_link
    rho: 0.95            # [kg/m]   System I
    EI: 500              # [N m^2]  System I
    length: 1.5          # [m]      System I
    sections: 100        # controller sections N
    k_v: 0               # [N s/m^2]
  tip:
    type: end_effector
    lambda_f: 0.1       # [1/s]
    lambda_m: 0.1       # [1/s]

connections:
  - [hub.T, link.B]
  - [link.T, tip.B]

task:
  end_effector: tip
  trajectory: {type: rest_to_rest, distance: 0.15, duration: 5.0, start: 0.0}  # 0.1 rad x 1.5 m [m]

controller:
  type: vdc
  propagation: series
  series_order: 2
  jet_cutoff: 5.0                    # [Hz]
  base_force_law: velocity
  base_damper: {type: filtered, order: 4, cutoff: 10.0}

plant:
  elements: 20
  flexible_modes: all
  zeta: 0.002

simulation:
  dt: 1e-3               # [s]
  duration: 30.0         # [s]
