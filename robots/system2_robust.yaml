# System II of the seed paper (Zhu, Lange, Callot, IFAC 2008) with Table 1's eight gains and the robust
# implementation of the same law (docs/theory.md section 3b): series propagation K = 2 with a 5 Hz jet filter,
# base dampers on low-passed velocity errors, on a converged plant (20 elements, all modes) with 0.2 % modal
# damping. Certified stable.
# Check it before running:  vdcgraph stability robots/system2_robust.yaml
schema_version: 1
name: system2_robust
description: "System II of the seed paper with the robust law of docs/theory.md section 3b on a converged, lightly damped plant"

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
  propagation: series                # band-limited flatness series instead of the march (docs/theory.md section 3b)
  series_order: 2                    # K = 2: base error about 1e-4 against exact beam solutions
  jet_cutoff: 5.0                    # [Hz] jet filter cutoff on the feedback parts of the tip signals
  base_force_law: velocity           # (51) in velocity form
  base_damper: {type: filtered, order: 4, cutoff: 10.0}   # 4 x first order at 10 Hz on the velocity errors

plant:
  elements: 20           # Hermite elements per link: converged (first modes to 1e-5)
  flexible_modes: all    # the whole mesh: no truncation
  zeta: 0.002            # modal damping ratio of every flexible mode: the physical reason the robust law
                         # is stable (at zeta = 0 no sampled damper is passive: see `vdcgraph stability --zeta 0`)

simulation:
  dt: 1e-3               # [s]  the paper's dT = 1 ms (docs/theory.md section 3)
  duration: 30.0         # [s]  docs/theory.md section 3 (error decays to 1e-6 m and below)
