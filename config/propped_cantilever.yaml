# Source: the classic propped cantilever (Euler-Bernoulli; e.g. Roark's
# Formulas for Stress and Strain, Table 8.1 case 2e): clamped at the root,
# simply supported (pinned) at the tip. Section: Su & Cesnik (2011),
# Int. J. Solids Struct. 48, Table 1 (the paper's isotropic cantilever).
# The prop is an ABSOLUTE PIN (no b: fixed to the body frame, position only,
# rotation free) at the tip. Closed forms for a small uniform load w [N/m]:
# prop reaction 3 w L / 8, largest deflection w L^4 / (185 EI_y) at
# x = 0.4215 L; first flap frequency 3.9266^2 sqrt(EI_y / (m L^4)) =
# 344.8 rad/s (54.9 Hz) vs 78.6 rad/s for the free cantilever.
# Span along the body x axis (z up), 20 elements, no damping, no gravity.
# The pin also holds the tip axially, so large deflections stretch the beam
# (membrane tension): only small loads follow the linear closed forms.
members:
  - name: beam
    root: {position: [0.0, 0.0, 0.0], axes: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}
    length: 1.0                       # m
    elements: 20
    section:
      mass_per_length: 0.10           # kg/m
      cg: [0.0, 0.0]                  # (r_y, r_z) m
      inertia: {xx: 1.30e-4, yy: 5.00e-6, zz: 1.25e-4}   # kg m
      stiffness: {EA: 1.00e+6, GJ: 80.0, EIy: 50.0, EIz: 1.25e+3}   # N, N m^2
      damping: 0.0                    # s
constraints:
  - {name: prop, type: pin, a: {member: beam, s: 1.0}}    # absolute: no b
stations:
  mid: {member: beam, s: 0.5}
  tip: {member: beam, s: 1.0}
