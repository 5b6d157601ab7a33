# A small horizontal tail for the flying default wing, to run as a third
# wing_node beside config/hale_wing_flight.yaml (right wing) and
# config/hale_wing_flight_left.yaml (left wing) (bench/bench_ros.py).
# NOT from a published aircraft: every value below is chosen here, in the
# proportions of a HALE tail (span 5 m, chord 0.5 m, 10 m behind the wing's
# root, at the wing's 20 km flight condition), only so that three nodes
# have three different, plausible structures to step:
#  * two members from the tail's centre, the right half (span along -y) and
#    the mirrored left half (span along +y, w_z down: the mirrored-left-wing
#    case of the air loads, docs/file-formats.md "aero"), 2.5 m and 4
#    elements each, zero incidence (no trim: the tail carries its weight
#    through its root, its own lift at zero incidence is small);
#  * section: 0.3 kg/m, I_xx = 0.01 kg m (split 5e-5 / 0.00995 as the wing's),
#    GJ = 2e3, EIy = 4e3, EIz = 8e5 N m^2, EA = 1e9 N, damping alpha 0.01 s,
#    beam line and centre of gravity at 50% chord;
#  * Euler-Bernoulli estimate of the first flap frequency of a half:
#    1.8751^2 sqrt(EIy / (m L^4)) = 65 rad/s (10 Hz); torsional divergence
#    (aerodynamic centre 0.125 m ahead of the beam line, cl_alpha 2 pi)
#    about 210 m/s, far above the 25 m/s freestream.
# Frame: REP-103 body frame (x forward, y left, z up) of the aircraft.
gravity: [0.0, 0.0, -9.81]            # m/s^2, body frame
members:
  - name: right
    root:
      position: [-10.0, 0.0, 0.0]     # m, body frame: 10 m behind the wing root
      axes:                           # rows w_x, w_y, w_z in the body frame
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
      reference_axis: 0.5             # beam line at 50% chord from the leading edge
  - name: left
    root:
      position: [-10.0, 0.0, 0.0]
      axes:                           # mirror image: w_y to the leading edge, w_z = w_x x w_y down
        - [0.0, 1.0, 0.0]
        - [1.0, 0.0, 0.0]
        - [0.0, 0.0, -1.0]
    length: 2.5
    elements: 4
    section: *tail
stations:
  right_tip: {member: right, s: 2.5}
  left_tip:  {member: left,  s: 2.5}
gauges:
  # surface strain eps_x - y k_z + z k_y (local frame, m); 12%-thick section
  # (surface at +-0.03 m); the left half's upper surface is local z = -0.03
  - {name: right_root_upper, member: right, s: 0.0, y: 0.0, z: 0.03}
  - {name: left_root_upper,  member: left,  s: 0.0, y: 0.0, z: -0.03}
imus:
  - {name: right_tip, member: right, s: 2.5}
  - {name: left_tip,  member: left,  s: 2.5}
aero:
  air_density: 0.0889                 # kg/m^3 (20 km)
  freestream: [-25.0, 0.0, 0.0]       # m/s, air relative to the body (flight along +x)
  surfaces:
    - member: right
      lift_slope: 6.283185307179586   # 1/rad
      model: unsteady                 # Peters finite-state inflow
      flaps: [{name: elevator_right, s_range: [0.5, 2.5], cl_delta: 1.0, cm_delta: -0.2}]
    - member: left
      lift_slope: 6.283185307179586
      model: unsteady
      flaps: [{name: elevator_left, s_range: [0.5, 2.5], cl_delta: 1.0, cm_delta: -0.2}]
