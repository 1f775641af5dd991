# The scale case (issue 5): ten flexible links (System I material, 0.75 m each, 7.5 m in all) joined by nine
# actuated revolute joints on a free-floating base, end effector at the last tip. Plant: 10 x 20 elements
# (200 Hermite elements, 411 coordinates), all modes, 0.2 % modal damping. The joints hold q_d = 0 (no
# task.joints). Gains are copied from robots/two_link_arm.yaml and certified as they are
# (`vdcgraph stability robots/chain10.yaml`).
# Format: docs/format.md.   Check: vdcgraph validate robots/chain10.yaml
schema_version: 1
name: chain10
description: "Ten flexible 0.75 m links and nine actuated joints on a free-floating base (the scale case)"

subsystems:
  base:
    type: base
    actuation: free      # force and moment at the base
    k_fB: 1.0           # [N s/m]      as robots/two_link_arm.yaml (0.2 x Table 1's System I)
    k_mB: 0.5           # [N m s]      as robots/two_link_arm.yaml
  link1: &link           # every link shares these parameters (YAML merge keys below)
    type: flexible_link
    rho: 0.95            # [kg/m]   System I
    EI: 500              # [N m^2]  System I
    length: 0.75         # [m]
    sections: 25         # controller sections per link
    k_v: 0               # [N s/m^2]
  joint1: &joint         # every joint shares these parameters
    type: revolute_joint
    k_q: 0.1             # [N m s/rad]
    lambda_q: 0.1        # [1/s]
    damper: {type: filtered, order: 4, cutoff: 10.0}
  link2: {<<: *link}
  joint2: {<<: *joint}
  link3: {<<: *link}
  joint3: {<<: *joint}
  link4: {<<: *link}
  joint4: {<<: *joint}
  link5: {<<: *link}
  joint5: {<<: *joint}
  link6: {<<: *link}
  joint6: {<<: *joint}
  link7: {<<: *link}
  joint7: {<<: *joint}
  link8: {<<: *link}
  joint8: {<<: *joint}
  link9: {<<: *link}
  joint9: {<<: *joint}
  link10: {<<: *link}
  tip:
    type: end_effector
    lambda_f: 0.1       # [1/s]
    lambda_m: 0.1       # [1/s]

connections:
  - [base.T, link1.B]
  - [link1.T, joint1.B]
  - [joint1.T, link2.B]
  - [link2.T, joint2.B]
  - [joint2.T, link3.B]
  - [link3.T, joint3.B]
  - [joint3.T, link4.B]
  - [link4.T, joint4.B]
  - [joint4.T, link5.B]
  - [link5.T, joint5.B]
  - [joint5.T, link6.B]
  - [link6.T, joint6.B]
  - [joint6.T, link7.B]
  - [link7.T, joint7.B]
  - [joint7.T, link8.B]
  - [link8.T, joint8.B]
  - [joint8.T, link9.B]
  - [link9.T, joint9.B]
  - [joint9.T, link10.B]
  - [link10.T, tip.B]

task:
  end_effector: tip
  trajectory: {type: rest_to_rest, distance: 0.1, duration: 5.0, start: 0.0}   # [m], [s], [s]

controller:
  type: vdc
  propagation: series
  series_order: 2
  jet_cutoff: 5.0                    # [Hz]
  base_force_law: velocity
  base_damper: {type: filtered, order: 4, cutoff: 10.0}

plant:
  elements: 20           # per link: 200 elements in all
  flexible_modes: all
  zeta: 0.002

simulation:
  dt: 1e-3               # [s]
  duration: 10.0         # [s]
