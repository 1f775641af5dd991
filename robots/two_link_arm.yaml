# Two flexible links joined by an actuated revolute joint on a free-floating base (issue 5): System I's
# material cut into two 0.75 m halves with a motor between them. Base gains are 0.2 x Table 1's (System I,
# robots/paper_system1.yaml; link 1 has 8 x less inertia than the whole arm, certified with `vdcgraph stability`); the joint law is tau = tau_r + k_q (qd_r - qd), qd_r = qd_d + lambda_q (q_d - q)
# (docs/theory.md section 4), on filtered velocity errors; the plant is converged with 0.2 % modal damping.
# The task moves the tip by 0.1 m in 5 s while the joint holds q_d = 0.
# Format: docs/format.md.   Check: vdcgraph validate robots/two_link_arm.yaml; vdcgraph stability ...
schema_version: 1
name: two_link_arm
description: "Two flexible 0.75 m links (System I material) and an actuated joint on a free-floating base"

subsystems:
  base:
    type: base
    actuation: free      # force and moment at the base (the paper's free-floating space system)
    k_fB: 1.0           # [N s/m]      0.2 x Table 1's 5 (System I)
    k_mB: 0.5           # [N m s]      0.2 x Table 1's 2.5 (System I)
  link1:
    type: flexible_link
    rho: 0.95            # [kg/m]   System I
    EI: 500              # [N m^2]  System I
    length: 0.75         # [m]      half of System I
    sections: 50         # controller sections N
    k_v: 0               # [N s/m^2]
  joint:
    type: revolute_joint
    k_q: 0.1             # [N m s/rad]  joint velocity gain
    lambda_q: 0.1        # [1/s]        joint angle-error gain
    damper: {type: filtered, order: 4, cutoff: 10.0}   # 4 x first order at 10 Hz on the velocity error
  link2:
    type: flexible_link
    rho: 0.95
    EI: 500
    length: 0.75
    sections: 50
    k_v: 0
  tip:
    type: end_effector
    lambda_f: 0.1       # [1/s]  as robots/paper_system1.yaml
    lambda_m: 0.1       # [1/s]

connections:
  - [base.T, link1.B]
  - [link1.T, joint.B]
  - [joint.T, link2.B]
  - [link2.T, tip.B]

task:
  end_effector: tip
  trajectory: {type: rest_to_rest, distance: 0.1, duration: 5.0, start: 0.0}   # [m], [s], [s]
  joints:
    joint: {type: hold, position: 0.0}   # [rad] the joint holds q_d = 0 (also the default)

controller:
  type: vdc
  propagation: series                # K = 2 series, segment by segment (docs/theory.md section 3b)
  series_order: 2
  jet_cutoff: 5.0                    # [Hz]
  base_force_law: velocity
  base_damper: {type: filtered, order: 4, cutoff: 10.0}

plant:
  elements: 20           # per link
  flexible_modes: all
  zeta: 0.002            # modal damping ratio of every flexible mode

simulation:
  dt: 1e-3               # [s]
  duration: 60.0         # [s]
