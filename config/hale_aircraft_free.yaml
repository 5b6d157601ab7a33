# The free-flying HALE aircraft of Patil, Hodges & Cesnik (2001) for issue 17
# (free flight, trim, flight modes: docs/theory/flight-dynamics.md): the
# members of config/hale_aircraft.yaml plus a vertical tail, a rigid
# fuselage/payload with one thruster, and a free_flight block.
#
# Sourced (Patil, Hodges & Cesnik, "Nonlinear aeroelasticity and flight
# dynamics of high-altitude long-endurance aircraft", J. Aircraft 38(1),
# 88-94, 2001): the wing, 32 m span (2 x 16 m), chord 1 m, 0.75 kg/m,
# I_xx = 0.1 kg m, elastic axis and cg at 50% chord, GJ = 1e4, EIy = 2e4,
# EIz = 4e6 N m^2, 20 km altitude (rho = 0.0889 kg/m^3), 25 m/s; the
# horizontal tail's span 5 m and chord 0.5 m, 10 m behind the wing, as in
# the paper's aircraft.
# Chosen here (NOT in the source; marked "chosen"):
#  * the tail and fin sections (config/hale_aircraft.yaml's tail: 0.3 kg/m,
#    GJ = 2e3, EIy = 4e3, EIz = 8e5 N m^2), the fin (span 2.5 m, chord
#    0.5 m, at the tail), EA = 1e9 N, damping 0.01 s, the 1.446 deg wing
#    incidence of config/hale_aircraft.yaml, the wing's cd0 = 0.01;
#  * the fuselage/payload as a rigid body of 10 kg at x = +1.5 m (ahead of
#    the wing's elastic axis: total cg at x = -0.21 m, about 0.27 chord
#    ahead of the strip-theory neutral point -0.48 m), inertia 1 kg m^2
#    about each axis; one thruster 'prop' at the body origin along +x;
#  * Peters inflow (8 states per strip) on every surface;
#  * the flaps: one 'elevator' on both tail halves (sign +1), one
#    'aileron' on both wings (sign -1 on the left: roll), a 'rudder' on
#    the fin.
# Masses: 2 x 12 kg wing + 2 x 0.75 kg tail + 0.75 kg fin + 10 kg body = 36.25 kg.
# Frame: B = FLU (REP-103: x forward, y left, z up), world ENU; gravity is
# the world's default (0, 0, -9.81) m/s^2.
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
  - name: fin
    root:
      position: [-10.0, 0.0, 0.0]     # m: the vertical tail on the tail boom's end
      axes:                           # span up, leading edge forward, w_z = +y
        - [0.0, 0.0, 1.0]
        - [1.0, 0.0, 0.0]
        - [0.0, 1.0, 0.0]
    length: 2.5
    elements: 4
    section: *tail
body:                                 # chosen: fuselage and payload (rigid)
  mass: 10.0                          # kg
  cg: [1.5, 0.0, 0.0]                 # m, B
  inertia: {xx: 1.0, yy: 1.0, zz: 1.0}   # kg m^2 about the cg
  thrusters:
    - {name: prop, position: [0.0, 0.0, 0.0], direction: [1.0, 0.0, 0.0]}
free_flight:
  world: ENU
  initial:                            # velocity: -freestream (flight along +x at 25 m/s)
    position: [0.0, 0.0, 20000.0]     # m, world: 20 km
    attitude: {roll: 0.0, pitch: 0.0, yaw: 0.0}
stations:
  right_tip:      {member: wing_right, s: 16.0}
  left_tip:       {member: wing_left,  s: 16.0}
  tail_right_tip: {member: tail_right, s: 2.5}
  tail_left_tip:  {member: tail_left,  s: 2.5}
  fin_tip:        {member: fin, s: 2.5}
gauges:
  - {name: right_root_upper, member: wing_right, s: 0.0, y: 0.0, z: 0.06}
  - {name: left_root_upper,  member: wing_left,  s: 0.0, y: 0.0, z: -0.06}
imus:
  - {name: right_tip, member: wing_right, s: 16.0}
  - {name: left_tip,  member: wing_left,  s: 16.0}
aero:
  air_density: 0.0889                 # kg/m^3 (20 km)
  freestream: [-25.0, 0.0, 0.0]       # m/s: the initial airspeed (flight along +x)
  surfaces:
    - member: wing_right
      lift_slope: 6.283185307179586   # 1/rad
      cd0: 0.01                       # chosen: profile drag (the thrust then has work to do)
      model: unsteady                 # Peters finite-state inflow
      flaps: [{name: aileron, s_range: [12.0, 16.0], cl_delta: 1.0, cm_delta: -0.2}]
    - member: wing_left
      lift_slope: 6.283185307179586
      cd0: 0.01                       # chosen: profile drag (the thrust then has work to do)
      model: unsteady                 # Peters finite-state inflow
      flaps: [{name: aileron, s_range: [12.0, 16.0], cl_delta: 1.0, cm_delta: -0.2, sign: -1}]
    - member: tail_right
      lift_slope: 6.283185307179586
      model: unsteady                 # Peters finite-state inflow
      flaps: [{name: elevator, s_range: [0.5, 2.5], cl_delta: 1.0, cm_delta: -0.2}]
    - member: tail_left
      lift_slope: 6.283185307179586
      model: unsteady                 # Peters finite-state inflow
      flaps: [{name: elevator, s_range: [0.5, 2.5], cl_delta: 1.0, cm_delta: -0.2}]
    - member: fin
      lift_slope: 6.283185307179586
      model: unsteady                 # Peters finite-state inflow
      flaps: [{name: rudder, s_range: [0.5, 2.5], cl_delta: 1.0, cm_delta: -0.2}]
