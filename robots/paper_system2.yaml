# System II of Zhu, Lange, Callot, "Virtual Decomposition Control of a Planar Flexible-Link Robot"
# (IFAC World Congress 2008): a heavy, long, stiff arm on a free-floating (force + moment actuated) base, with
# the paper's law as printed (marching (40)-(46), raw sampled base dampers) and all eight gains of Table 1.
# The plant is truncated to the rigid modes + 1 flexible mode, undamped: stable there.
# Format: docs/format.md.   Check: vdcgraph stability robots/paper_system2.yaml
#
# The printed law DIVERGES on the converged plant (docs/theory.md section 3: radius 1.12 at 403 Hz): try
#   vdcgraph simulate robots/paper_system2.yaml --plant-modes all
schema_version: 1
name: paper_system2
description: "System II of the seed paper: one flexible link (rho 11.8 kg/m, EI 1.08e7 N m^2, l 6.8 m) on a free base"

subsystems:
  base:
    type: base
    actuation: free      # force and moment actuated: the paper's free-floating space system (Section 5)
    k_fB: 216.0         # [N s/m]   Table 1, System II
    k_mB: 1080.0        # [N m s]   Table 1, System II
  link:
    type: flexible_link
    rho: 11.8            # [kg/m]   Table 1, System II
    EI: 1.08e7           # [N m^2]  Table 1, System II
    length: 6.8          # [m]      Table 1, System II
    sections: 100        # N        the paper's N = 100 (docs/theory.md section 3)
    k_v: 0               # [N s/m^2] k_v = 0 as in the paper's Section 5 (docs/theory.md section 2)
  tip:
    type: end_effector
    lambda_f: 0.5       # [1/s]     Table 1, System II   (47)
    lambda_m: 0.5       # [1/s]     Table 1, System II   (48)
    k_fv: 10.8      # [N s/m]   Table 1, System II   (49)
    k_fI: 0.108     # [N/m]     Table 1, System II   (49)
    k_mv: 0.618     # [N m s]   Table 1, System II   (50)
    k_mI: 6.19e3    # [N m]     Table 1, System II   (50)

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
  flexible_modes: 1      # rigid + 1 flexible mode: stable truncation, plausibly the paper's (docs/theory.md section 3)
  zeta: 0.0              # undamped, as in the paper (docs/theory.md section 3)

simulation:
  dt: 1e-3               # [s]  the paper's dT = 1 ms (docs/theory.md section 3)
  duration: 30.0         # [s]  docs/theory.md section 3 (error decays to 1e-6 m and below)
