# System II of the seed paper with the robust law (system2_robust) plus active vibration damping (issue 17,
# docs/damping.md): as robots/system1_damped.yaml, two band-pass paths on collocated combinations of the
# base's velocity errors e_f + w e_m driving f_B and m_B in the ratio 1 : w; started from w = 0.865 m (nulls
# mode 2) around mode 1 and w = 0.618 m (nulls mode 3) around mode 2 (the free-free beam's shape ratios,
# 0.127 l), then tuned by `vdcgraph tune` (400 + 300 evaluations). Mode 1 is damped robustly; mode 2
# (203 Hz, where the 1 ms loop lags 73 degrees) is not: see docs/damping.md.
# Certified on every member:  vdcgraph stability robots/system2_damped.yaml --plant-set
schema_version: 1
name: system2_damped
description: "System II, Table 1 gains, robust law plus tuned active damping paths, certified over a plant set"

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
  damping:                           # active paths in parallel to the base dampers (docs/damping.md)
    f_B:
      - {type: band_pass, gain: 6574.59, frequency: 92.4283, zeta: 0.696407, rolloff: 1, rolloff_cutoff: 320.289,
         mix: {f_B: 1, m_B: 0.86847}}  # mode 1 [N s/m, Hz, -, -, Hz] on e_f + w e_m [w: m]
      - {type: band_pass, gain: 4710.1, frequency: 386.557, zeta: 0.235948, rolloff: 1, rolloff_cutoff: 453.047,
         mix: {f_B: 1, m_B: 0.576696}}    # around mode 2 (w near the 0.618 m that nulls mode 3)
    m_B:
      - {type: band_pass, gain: 3268.39, frequency: 92.4283, zeta: 0.696407, rolloff: 1, rolloff_cutoff: 320.289,
         mix: {f_B: 1, m_B: 0.86847}}  # [N s, ...]: the collocated partner
      - {type: band_pass, gain: 3164.3, frequency: 386.557, zeta: 0.235948, rolloff: 1, rolloff_cutoff: 453.047,
         mix: {f_B: 1, m_B: 0.576696}}

plant:
  elements: 20           # Hermite elements per link: converged (first modes to 1e-5)
  flexible_modes: all    # the whole mesh: no truncation
  zeta: 0.002            # modal damping ratio of every flexible mode: the physical reason the robust law
                         # is stable (at zeta = 0 no sampled damper is passive: see `vdcgraph stability --zeta 0`)

simulation:
  dt: 1e-3               # [s]  the paper's dT = 1 ms (docs/theory.md section 3)
  duration: 30.0         # [s]  docs/theory.md section 3 (error decays to 1e-6 m and below)

plant_set:               # the plants it is certified on (issue 17): the 3 x 3 grid and 50 random members
  grid:
    zeta: [5.0e-4, 2.0e-3, 1.0e-2]
    EI_scale: [0.8, 1.0, 1.25]
  samples:
    count: 50
    seed: 17
    parameters:
      zeta: {log_uniform: [5.0e-4, 1.0e-2]}
      EI_scale: {uniform: [0.8, 1.25]}
  modes: 2               # the damping metric follows flexible modes 1 and 2
  band: 0.3              # +-30 % around each member's own mode frequency
