# System II of the seed paper with the robust law (system2_robust) plus active vibration damping (issue 17,
# docs/damping.md): as robots/system1_damped.yaml, a band-pass pair on the collocated combination e_f + w e_m
# of the base's velocity errors around mode 1 (started from w = 0.865 m, which nulls mode 2), and for mode 2
# (203 Hz) a PPF pair (issue 17's form) on e_f + w e_m with w near 0.618 m, the ratio that nulls mode 3
# (398 Hz). At 203 Hz the loop lags a velocity feedback by about 77 degrees (the backward difference (38) and
# the hold): a band-pass (phase 0 at its centre, less in its zero-order-hold form) cannot make that up; the
# PPF (a negative resonance behind a double real pole) leads by 116 degrees there, 80 in its zero-order-hold
# form, and so damps mode 2 (docs/damping.md).
# Both pairs were tuned by `vdcgraph tune --mode2-weight 10` (400 + 400 evaluations) on the payload-free grid;
# the plant set adds a 0-4 kg payload at the tip that the controller does not know of (certified up to 8 kg).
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
      - {type: band_pass, gain: 6688.76, frequency: 102.895, zeta: 0.646769, rolloff: 1, rolloff_cutoff: 436.685,
         mix: {f_B: 1, m_B: 0.876053}}  # mode 1 [N s/m, Hz, -, -, Hz] on e_f + w e_m [w: m]
      - {type: ppf, gain: 4349.74, frequency: 209.117, zeta: 0.189215, corner: 276.002,
         mix: {f_B: 1, m_B: 0.622148}}    # mode 2 [N s/m, Hz, -, Hz] (w: nulls mode 3)
    m_B:
      - {type: band_pass, gain: 3412.71, frequency: 102.895, zeta: 0.646769, rolloff: 1, rolloff_cutoff: 436.685,
         mix: {f_B: 1, m_B: 0.876053}}  # [N s, ...]: its partner on m_B
      - {type: ppf, gain: 946.423, frequency: 209.117, zeta: 0.189215, corner: 276.002,
         mix: {f_B: 1, m_B: 0.622148}}

plant:
  elements: 20           # Hermite elements per link: converged (first modes to 1e-5)
  flexible_modes: all    # the whole mesh: no truncation
  zeta: 0.002            # modal damping ratio of every flexible mode: the physical reason the robust law
                         # is stable (at zeta = 0 no sampled damper is passive: see `vdcgraph stability --zeta 0`)

simulation:
  dt: 1e-3               # [s]  the paper's dT = 1 ms (docs/theory.md section 3)
  duration: 30.0         # [s]  docs/theory.md section 3 (error decays to 1e-6 m and below)

plant_set:               # the plants it is certified on (issue 17): the 3 x 3 x 3 grid and 50 random members
  grid:
    zeta: [5.0e-4, 2.0e-3, 1.0e-2]
    EI_scale: [0.8, 1.0, 1.25]
    payload: [0.0, 2.0, 4.0]   # [kg] at the tip, plant only (up to 5 % of the link's 80.2 kg)
  samples:
    count: 50
    seed: 17
    parameters:
      zeta: {log_uniform: [5.0e-4, 1.0e-2]}
      EI_scale: {uniform: [0.8, 1.25]}
      payload: {uniform: [0.0, 4.0]}
  modes: 2               # the damping metric follows flexible modes 1 and 2
  band: 0.3              # +-30 % around each member's own mode frequency
