# A whole HALE aircraft in ONE model: the flying default wing both sides and
# a horizontal tail, four root members clamped to the body at their
# positions, for the flight-stack co-simulation (docs/cosimulation.md): the
# flight stack owns the rigid body (fuselage) and takes one root wrench per
# member; `strainbeam static config/hale_aircraft.yaml --json --dt 0.005`
# gives the mass properties and the added mass it needs.
#
# Sourced: the wing, the HALE wing of Patil, Hodges & Cesnik, "Nonlinear
# aeroelasticity and flight dynamics of high-altitude long-endurance
# aircraft", J. Aircraft 38(1), 88-94, 2001: half span 16 m, chord 1 m,
# 0.75 kg/m, rotational moment of inertia 0.1 kg m, elastic axis and centre
# of gravity at 50% chord, GJ = 1e4, EIy (flat) = 2e4, EIz (edge) = 4e6
# N m^2, 20 km altitude (rho = 0.0889 kg/m^3).
# Chosen here (not in the source), as in config/hale_wing_flight.yaml
# (right wing) and config/hale_wing_flight_left.yaml (its mirror image,
# w_z down: the mirrored-left-wing case of the air loads,
# docs/file-formats.md "aero"):
#  * EA = 1e9 N, I_xx split 5e-4 / 0.0995, damping alpha = 0.01 s,
#    16 elements of 1 m per half wing, the 25 m/s freestream, the aileron;
#  * the root incidence 1.446 deg nose up at which each half wing's lift
#    carries its own weight (root force fz = 0; scripts/find_trim.py on the
#    single wing), NOT an aircraft trim: the body's weight and the tail's
#    balance are the flight stack's business;
#  * both wing roots at the body origin (a fuselage of zero width).
# Chosen here, the tail (config/tail.yaml, not from a published aircraft):
# span 2 x 2.5 m, chord 0.5 m, 0.3 kg/m, I_xx = 0.01 kg m, GJ = 2e3, EIy =
# 4e3, EIz = 8e5 N m^2, EA = 1e9 N, damping 0.01 s, zero incidence, its
# root 10 m behind the wing roots at x = -10 m.
# Masses: 2 x 12 kg wing + 2 x 0.75 kg tail = 25.5 kg.
# Frame: REP-103 body frame of the aircraft (x forward, y left, z up).
gravity: [0.0, 0.0, -9.81]            # m/s^2, body frame
members:
  - name: wing_right
    root:
      position: [0.0, 0.0, 0.0]       # m, body frame
      axes:                           # rows w_x, w_y, w_z in the body frame
        - [0.0, -1.0, 0.0]                  # w_x: span along -y
        - [0.999681550, 0.0, 0.025234879]   # w_y: leading edge, 1.446 deg nose up
        - [-0.025234879, 0.0, 0.999681550]  # w_z: up
    length: 16.0                      # m, half span
    elements: 16
    section: &hale
      mass_per_length: 0.75           # kg/m
      cg: [0.0, 0.0]                  # (r_y, r_z) m: centre of gravity on the elastic axis
      inertia: {xx: 0.1, yy: 5.0e-4, zz: 0.0995}   # kg m
      stiffness: {EA: 1.0e+9, GJ: 1.0e+4, EIy: 2.0e+4, EIz: 4.0e+6}   # N, N m^2
      damping: 0.01                   # s
      chord: 1.0                      # m
      reference_axis: 0.5             # beam line at 50% chord from the leading edge
  - name: wing_left
    root:
      position: [0.0, 0.0, 0.0]
      axes:                           # the mirror image: w_z = w_x x w_y points DOWN
        - [0.0, 1.0, 0.0]                   # w_x: span along +y
        - [0.999681550, 0.0, 0.025234879]   # w_y: leading edge, 1.446 deg nose up
        - [0.025234879, 0.0, -0.999681550]  # w_z: down
    length: 16.0
    elements: 16
    section: *hale
  - name: tail_right
    root:
      position: [-10.0, 0.0, 0.0]     # m: 10 m behind the wing roots
      axes:
        - [0.0, -1.0, 0.0]
        - [1.0,  0.0, 0.0]
        - [0.0,  0.0, 1.0]
    length: 2.5                       # m
    elements: 4
    section: &tail
      mass_per_length: 0.3            # kg/m
      cg: [0.0, 0.0]                  # (r_y, r_z) m
      inertia: {xx: 0.01, yy: 5.0e-5, zz: 0.00995}   # kg m
      stiffness: {EA: 1.0e+9, GJ: 2.0e+3, EIy: 4.0e+3, EIz: 8.0e+5}   # N, N m^2
      damping: 0.01                   # s
      chord: 0.5                      # m
      reference_axis: 0.5
  - name: tail_left
    root:
      position: [-10.0, 0.0, 0.0]
      axes:                           # mirror image: w_z down
        - [0.0, 1.0, 0.0]
        - [1.0, 0.0, 0.0]
        - [0.0, 0.0, -1.0]
    length: 2.5
    elements: 4
    section: *tail
stations:
  right_tip:      {member: wing_right, s: 16.0}
  left_tip:       {member: wing_left,  s: 16.0}
  tail_right_tip: {member: tail_right, s: 2.5}
  tail_left_tip:  {member: tail_left,  s: 2.5}
gauges:
  # surface strain eps_x - y k_z + z k_y (local frame, m); on the mirrored
  # (left) members the upper surface is local z < 0
  - {name: right_root_upper, member: wing_right, s: 0.0, y: 0.0, z: 0.06}
  - {name: left_root_upper,  member: wing_left,  s: 0.0, y: 0.0, z: -0.06}
imus:
  - {name: right_tip, member: wing_right, s: 16.0}
  - {name: left_tip,  member: wing_left,  s: 16.0}
aero:
  air_density: 0.0889                 # kg/m^3 (20 km)
  freestream: [-25.0, 0.0, 0.0]       # m/s, air relative to the body (flight along +x)
  surfaces:
    - member: wing_right              # chord and reference_axis: the section's
      lift_slope: 6.283185307179586   # 1/rad
      model: unsteady                 # Peters finite-state inflow
      flaps: [{name: aileron_right, s_range: [12.0, 16.0], cl_delta: 1.0, cm_delta: -0.2}]
    - member: wing_left
      lift_slope: 6.283185307179586
      model: unsteady
      flaps: [{name: aileron_left, s_range: [12.0, 16.0], cl_delta: 1.0, cm_delta: -0.2}]
    - member: tail_right
      lift_slope: 6.283185307179586
      model: unsteady
      flaps: [{name: elevator_right, s_range: [0.5, 2.5], cl_delta: 1.0, cm_delta: -0.2}]
    - member: tail_left
      lift_slope: 6.283185307179586
      model: unsteady
      flaps: [{name: elevator_left, s_range: [0.5, 2.5], cl_delta: 1.0, cm_delta: -0.2}]
