# Source: Su & Cesnik (2011), "Strain-based geometrically nonlinear beam
# formulation for modeling very flexible aircraft", Int. J. Solids Struct.
# 48, 2349-2360, Table 1 (cantilever isotropic beam) and Sec. 3.1.
# Span along the body x axis as in the paper (B_x toward the right wing tip,
# B_y forward, B_z up), so the root axes are the identity. 20 elements, the
# finest discretization of the paper's Fig. 7. No damping, no gravity (the
# paper mentions neither). Loads: paper_table1_loads.yaml (static, Sec. 3.1)
# and paper_table1_sine.yaml (Eq. 71).
members:
  - name: beam
    root: {position: [0.0, 0.0, 0.0], axes: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}
    length: 1.0                       # m, span L
    elements: 20
    section:
      mass_per_length: 0.10           # kg/m
      cg: [0.0, 0.0]                  # (r_y, r_z) m
      inertia: {xx: 1.30e-4, yy: 5.00e-6, zz: 1.25e-4}   # kg m
      stiffness: {EA: 1.00e+6, GJ: 80.0, EIy: 50.0, EIz: 1.25e+3}   # N, N m^2
      damping: 0.0                    # s
stations:
  mid: {member: beam, s: 0.5}
  tip: {member: beam, s: 1.0}
gauges:
  # surface strain eps_x - y k_z + z k_y at the root; the paper gives no
  # section geometry, these surface points are only illustrative (1 cm)
  - {name: root_upper, member: beam, s: 0.0, y: 0.0, z: 0.01}
  - {name: root_lower, member: beam, s: 0.0, y: 0.0, z: -0.01}
