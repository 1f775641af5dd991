# System I of the seed paper cut into two welded halves: two 0.75 m links joined by a rigid cut
# ([half1.T, half2.B]), otherwise exactly robots/system1_robust.yaml. docs/theory.md section 4 ("Rigid cut"): the
# pair must behave exactly as the one 1.5 m link, N/2 controller sections and N/2 plant elements per half
# against N and N. The plant frequencies equal system1_robust's to 1e-9 (tests/plant/test_multilink.py).
# Format: docs/format.md.   Check: vdcgraph validate robots/welded_pair.yaml
schema_version: 1
name: welded_pair
description: "System I cut into two welded 0.75 m halves (must equal system1_robust)"

subsystems:
  base:
    type: base
    actuation: free      # force and moment actuated: the paper's free-floating space system
    k_fB: 5.0           # [N s/m]   Table 1, System I, as robots/system1_robust.yaml
    k_mB: 2.5           # [N m s]   Table 1, System I
  half1:
    type: flexible_link
    rho: 0.95            # [kg/m]   Table 1, System I
    EI: 500              # [N m^2]  Table 1, System I
    length: 0.75         # [m]      half of System I's 1.5 m
    sections: 50         # N/2 of system1_robust's N = 100
    k_v: 0               # [N s/m^2]
  half2:
    type: flexible_link
    rho: 0.95
    EI: 500
    length: 0.75
    sections: 50
    k_v: 0
  tip:
    type: end_effector
    lambda_f: 0.1       # [1/s]     Table 1, System I, as robots/system1_robust.yaml   (47)
    lambda_m: 0.1       # [1/s]     (48)
    k_fv: 0.001         # [N s/m]   (49)
    k_fI: 0.01          # [N/m]     (49)
    k_mv: 5.7e-5        # [N m s]   (50)
    k_mI: 0.057         # [N m]     (50)

connections:
  - [base.T, half1.B]
  - [half1.T, half2.B]   # a rigid cut: same V and F on both sides (docs/theory.md section 1)
  - [half2.T, tip.B]

task:
  end_effector: tip
  trajectory: {type: rest_to_rest, distance: 0.1, duration: 5.0, start: 0.0}   # [m], [s], [s]

controller:
  type: vdc
  propagation: series                # as system1_robust: K = 2, split at the cut (segment by segment)
  series_order: 2
  jet_cutoff: 5.0                    # [Hz]
  base_force_law: velocity
  base_damper: {type: filtered, order: 4, cutoff: 10.0}

plant:
  elements: 10           # per link: 2 x 10 = the 20 elements of system1_robust's one link
  flexible_modes: all
  zeta: 0.002

simulation:
  dt: 1e-3               # [s]
  duration: 60.0         # [s]
