# System I of Zhu, Lange, Callot, "Virtual Decomposition Control of a Planar Flexible-Link Robot"
# (IFAC World Congress 2008): a light flexible arm on a free-floating (force + moment actuated) base, with the
# paper's law as printed (marching (40)-(46), raw sampled base dampers) and all eight gains of Table 1.
# The plant is truncated to the rigid modes + 3 flexible modes, undamped: stable there (plausibly what the
# paper simulated). Format: docs/format.md.   Check: vdcgraph stability robots/paper_system1.yaml
#
# The printed law DIVERGES on the converged plant (docs/theory.md section 3: radius 1.61 at 500 Hz): try
#   vdcgraph simulate robots/paper_system1.yaml --plant-modes all
schema_version: 1
name: paper_system1
description: "System I of the seed paper: one flexible link (rho 0.95 kg/m, EI 500 N m^2, l 1.5 m) on a free base"

subsystems:
  base:
    type: base
    actuation: free      # force and moment actuated: the paper's free-floating space system (Section 5)
    k_fB: 5.0           # [N s/m]   Table 1, System I
    k_mB: 2.5           # [N m s]   Table 1, System I
  link:
    type: flexible_link
    rho: 0.95            # [kg/m]   Table 1, System I
    EI: 500              # [N m^2]  Table 1, System I
    length: 1.5          # [m]      Table 1, System I
    sections: 100        # N        the paper's N = 100 (docs/theory.md section 3)
    k_v: 0               # [N s/m^2] k_v = 0 as in the paper's Section 5 (docs/theory.md section 2)
  tip:
    type: end_effector
    lambda_f: 0.1       # [1/s]     Table 1, System I   (47)
    lambda_m: 0.1       # [1/s]     Table 1, System I   (48)
    k_fv: 0.001     # [N s/m]   Table 1, System I   (49)
    k_fI: 0.01      # [N/m]     Table 1, System I   (49)
    k_mv: 5.7e-5    # [N m s]   Table 1, System I   (50)
    k_mI: 0.057     # [N m]     Table 1, System I   (50)

connections:
  - [base.T, link.B]
  - [link.T, tip.B]

task:
  end_effector: tip
  trajectory:
    type: rest_to_rest   # the paper gives no trajectory; a smooth rest-to-rest move (docs/theory.md section 3)
    distance: 0.1        # [m]  docs/theory.md section 3 (prototype study)
    duration: 5.0        # [s]  docs/theory.md section 3
    start: 0.0           # [s]

controller:
  type: vdc
  propagation: marching              # the paper's tip-to-base marching (Section 4)
  base_force_law: velocity           # (51) in velocity form, as (27) and the gain's units say (docs/theory.md section 2)
  base_damper: backward_difference   # velocities by backward differences, the paper's (38)

plant:
  elements: 20           # Hermite elements: first three modes converged to 1e-5 (docs/theory.md section 5)
  flexible_modes: 3      # rigid + 3 flexible modes: stable truncation, plausibly the paper's (docs/theory.md section 3)
  zeta: 0.0              # undamped, as in the paper (docs/theory.md section 3)

simulation:
  dt: 1e-3               # [s]  the paper's dT = 1 ms (docs/theory.md section 3)
  duration: 60.0         # [s]  docs/theory.md section 3 (error decays to 1e-6 m and below)
