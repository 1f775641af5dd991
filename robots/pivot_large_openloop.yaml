# A flexible link turned through a large angle, in open loop: the seed paper's System I beam
# (rho 0.95 kg/m, EI 500 N m^2, l 1.5 m) on a frictionless pin at its base, no hub inertia, no gravity,
# no damping, straight along +x and at rest at t = 0. A torque pulse at the pin,
#     tau(t) = A sin(2 pi t / T) for 0 <= t <= T, 0 after;   T = 2 s,
#     A = pi^2 J / 4 = 2.637034926 N m with J = rho l^3 / 3 = 1.06875 kg m^2,
# would turn a rigid beam rest to rest by exactly pi/2; the flexible one turns by about that much and
# then rings about its new position. The torque is sampled every 1 ms and held (zero-order hold).
# The large-motion plant (floating frame at the pin, tangent to the beam there) follows it through the
# quarter turn. tests/plant/test_large_motion.py compares the run with an independent geometrically exact
# engine (tests/data/exudyn_large_pivot_rotation.md).
# Format: docs/format.md; formulation: docs/large_motion.md.   Run: vdcgraph simulate pivot_large_openloop
schema_version: 1
name: pivot_large_openloop
description: "System I link on a pin turned by pi/2 by a one-period sine torque pulse (open loop, large motion)"

subsystems:
  pin:
    type: base
    actuation: pivot     # moment only: the pin holds the base at the origin, its rotation is free
    k_mB: 0              # [N m s/rad]  unused in open loop
  link:
    type: flexible_link
    rho: 0.95            # [kg/m]   System I
    EI: 500              # [N m^2]  System I
    length: 1.5          # [m]      System I
  tip:
    type: end_effector
    lambda_f: 0          # [1/s]  unused in open loop
    lambda_m: 0          # [1/s]

connections:
  - [pin.T, link.B]
  - [link.T, tip.B]

controller:
  type: open_loop
  moment: {type: sine, amplitude: 2.637034926, frequency: 0.5, stop: 2.0}   # [N m], [Hz], [s]: tau(t)

plant:
  model: large_motion
  elements: 20           # Hermite elements per link
  link_modes: 8          # clamped-free modes kept per link
  substeps: 4            # integrator steps per 1 ms (integrator: modal_hold, the default; docs/large_motion.md)
  centrifugal_stiffening: true
  zeta: 0.0              # undamped, as the reference

simulation:
  dt: 1e-3               # [s]
  duration: 3.0          # [s]
