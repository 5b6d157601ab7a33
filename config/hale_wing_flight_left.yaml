# The LEFT wing of the flying default wing: the mirror image, in the body
# x-z plane (y -> -y), of config/hale_wing_flight.yaml (the right wing, whose
# header gives the source, the HALE wing of Patil, Hodges & Cesnik, J.
# Aircraft 38(1), 88-94, 2001, and the trim), with the same section, air
# loads, trim incidence (1.446 deg nose up) and stations.  A mirror image
# of a right-handed frame is left-handed, so the local frame is w_x =
# (0, 1, 0) (span along +y), w_y toward the leading edge as on the right
# wing, and w_z = w_x x w_y pointing DOWN: the mirrored-left-wing case of
# the air loads (docs/file-formats.md, "aero": a_z = -w_z, so lift, incidence
# and flap signs stay right).  Gauge surface points and IMU frames follow
# w_z (the upper surface is local z = -0.06 m).  The right wing's static
# aeroelastic equilibrium mirrors onto this one's (test/node/
# test_three_wings.py checks it).  bench/bench_ros.py runs it beside the
# right wing and config/tail.yaml as three wing_nodes.
gravity: [0.0, 0.0, -9.81]            # m/s^2, body frame
members:
  - name: wing
    root:
      position: [0.0, 0.0, 0.0]       # m, body frame
      axes:                           # rows w_x, w_y, w_z in the body frame
        - [0.0, 1.0, 0.0]  # w_x: span along +y
        - [0.999681550, 0.0, 0.025234879]  # w_y: toward the leading edge, 1.446 deg nose up
        - [0.025234879, 0.0, -0.999681550]  # w_z = w_x x w_y: DOWN (right-handed)
    length: 16.0                      # m, half span
    elements: 16
    section:
      mass_per_length: 0.75           # kg/m
      cg: [0.0, 0.0]                  # (r_y, r_z) m: centre of gravity on the elastic axis
      inertia: {xx: 0.1, yy: 5.0e-4, zz: 0.0995}   # kg m
      stiffness: {EA: 1.0e+9, GJ: 1.0e+4, EIy: 2.0e+4, EIz: 4.0e+6}   # N, N m^2
      damping: 0.01                   # s
      chord: 1.0                      # m
      reference_axis: 0.5             # beam line at 50% chord from the leading edge
stations:
  quarter:       {member: wing, s: 4.0}
  mid:           {member: wing, s: 8.0}
  three_quarter: {member: wing, s: 12.0}
  tip:           {member: wing, s: 16.0}
gauges:
  # surface strain eps_x - y k_z + z k_y (local frame, m); w_z points down
  # here, so the upper surface is z = -0.06; tip up -> upper surface in
  # compression (negative), as on the right wing
  - {name: root_upper,    member: wing, s: 0.0, y: 0.0,  z: -0.06}
  - {name: root_lower,    member: wing, s: 0.0, y: 0.0,  z: 0.06}
  - {name: root_leading,  member: wing, s: 0.0, y: 0.5,  z: 0.0}
  - {name: root_trailing, member: wing, s: 0.0, y: -0.5, z: 0.0}
  - {name: mid_upper,     member: wing, s: 8.0, y: 0.0,  z: -0.06}
imus:
  # virtual strapped-down IMUs (local frame: x along the span outboard,
  # y toward the leading edge, z DOWN on this wing); read specific force and
  # angular rate
  - {name: wingtip, member: wing, s: 16.0}
  - {name: wing_mid, member: wing, s: 8.0}
aero:
  air_density: 0.0889                 # kg/m^3 (20 km)
  freestream: [-25.0, 0.0, 0.0]       # m/s, air relative to the body (flight along +x)
  surfaces:
    - member: wing                    # chord and reference_axis: the section's
      lift_slope: 6.283185307179586   # 1/rad
      model: unsteady                 # Peters finite-state inflow
      flaps: [{name: aileron, s_range: [12.0, 16.0], cl_delta: 1.0, cm_delta: -0.2}]
