# Source: Su & Cesnik (2011), "Strain-based geometrically nonlinear beam
# formulation for modeling very flexible aircraft", Int. J. Solids Struct.
# 48, 2349-2360, Sec. 3.3 (beam with a relative displacement constraint),
# Fig. 10, with the Table 1 section properties for both members and 20
# elements per member as in the paper.
# The paper's Fig. 10 (its geometry) is not available; this is a
# REPRESENTATIVE joined beam built from the text: two cantilevers from
# different roots that meet at their tips. Chosen here (not in the source):
# both members 1.0 m long in the body x-y plane, roots clamped at
# y = +0.25 m ("front") and y = -0.25 m ("rear"), tips meeting at
# x = sqrt(1 - 0.25^2) = 0.9682458 m, y = 0 (each member swept by
# asin(0.25) = 14.48 deg). Span along x as in the paper's examples (x toward
# the tip, y forward, z up).
# Constraint: a relative WELD at the common tip (position and orientation
# of the two tip nodes stay equal), the paper's Eq. (56): h^b_mu = h^b_nv
# equates positions and orientations.
# No damping, no gravity. Load: joined_beam_loads.yaml (60 sin(20 t) N
# vertical at the common tip, paper Eq. 71); the paper's step is 0.002 s.
members:
  - name: front
    root:
      position: [0.0, 0.25, 0.0]      # m, body frame
      axes:                           # rows w_x, w_y, w_z: toward (0.9682458, 0, 0)
        - [0.9682458365518543, -0.25, 0.0]
        - [0.25, 0.9682458365518543, 0.0]
        - [0.0, 0.0, 1.0]
    length: 1.0                       # m
    elements: 20
    section: &table1
      mass_per_length: 0.10           # kg/m
      cg: [0.0, 0.0]                  # (r_y, r_z) m
      inertia: {xx: 1.30e-4, yy: 5.00e-6, zz: 1.25e-4}   # kg m
      stiffness: {EA: 1.00e+6, GJ: 80.0, EIy: 50.0, EIz: 1.25e+3}   # N, N m^2
      damping: 0.0                    # s
  - name: rear
    root:
      position: [0.0, -0.25, 0.0]
      axes:
        - [0.9682458365518543, 0.25, 0.0]
        - [-0.25, 0.9682458365518543, 0.0]
        - [0.0, 0.0, 1.0]
    length: 1.0
    elements: 20
    section: *table1
constraints:
  - {name: joint, type: weld, a: {member: front, s: 1.0}, b: {member: rear, s: 1.0}}
stations:
  front_mid: {member: front, s: 0.5}
  rear_mid:  {member: rear,  s: 0.5}
  front_tip: {member: front, s: 1.0}
  rear_tip:  {member: rear,  s: 1.0}
