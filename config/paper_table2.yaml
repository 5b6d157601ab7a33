# Source: Su & Cesnik (2011), "Strain-based geometrically nonlinear beam
# formulation for modeling very flexible aircraft", Int. J. Solids Struct.
# 48, 2349-2360, Table 2 (cantilever composite beam) and Sec. 3.4.
# Span along the body x axis as in the paper; 20 elements as in Sec. 3.4.
# Full symmetric 4x4 stiffness (order extension, twist, k_y, k_z) with the
# table's couplings k13, k14, k34; product of inertia I_yz and the centre of
# mass offset (r_y, r_z) from the table. No damping, no gravity. Load:
# paper_table2_sine.yaml (100 sin(20 t) N at the tip, Sec. 3.4).
members:
  - name: beam
    root: {position: [0.0, 0.0, 0.0], axes: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}
    length: 1.0                       # m
    elements: 20
    section:
      mass_per_length: 0.185          # kg/m
      cg: [-2.36e-2, 6.11e-4]         # (r_y, r_z) m
      inertia: {xx: 5.84e-4, yy: 1.05e-5, zz: 5.74e-4, xy: 0.0, xz: 0.0, yz: 2.87e-6}  # kg m
      stiffness_matrix:               # N, N m, N m^2
        - [ 2.23e+6,  0.0,   -1.47e+3, -5.24e+4]
        - [ 0.0,      63.2,   0.0,      0.0    ]
        - [-1.47e+3,  0.0,    1.26e+2,  34.7   ]
        - [-5.24e+4,  0.0,    34.7,     6.92e+3]
      damping: 0.0
stations:
  mid: {member: beam, s: 0.5}
  tip: {member: beam, s: 1.0}
