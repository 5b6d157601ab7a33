# Source: Su & Cesnik (2011), "Strain-based geometrically nonlinear beam
# formulation for modeling very flexible aircraft", Int. J. Solids Struct.
# 48, 2349-2360, Sec. 3.2 (transient response of a split beam), Fig. 8, with
# the Table 1 section properties for every member.
# The paper's Fig. 8 (its geometry) is not available; this is a
# REPRESENTATIVE split beam built from the text: a root member clamped at
# the body origin branching at its tip into two members ("front" and
# "rear"), each branch discretized into 10 elements as in the paper.
# Chosen here (not in the source): root member 0.5 m along the body x axis
# (10 elements); each branch 0.5 m long, leaving the root member's tip with
# a kink of +30 deg (front, toward +y) and -30 deg (rear) about the local z
# axis, in the x-y plane; so every element is 5 cm long, as in the 20-element
# 1 m cantilever of Sec. 3.1, and the tips lie 0.933 m out from the root. Span along x as in the paper's examples (x toward
# the tip, y forward, z up). No damping, no gravity (the paper mentions
# neither). Load: split_beam_loads.yaml (30 sin(20 t) N vertical at the
# front tip, paper Eq. 71); the paper's time step is 0.0025 s.
members:
  - name: root
    root: {position: [0.0, 0.0, 0.0], axes: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}
    length: 0.5                       # m
    elements: 10
    section: &table1
      mass_per_length: 0.10           # kg/m
      cg: [0.0, 0.0]                  # (r_y, r_z) m
      inertia: {xx: 1.30e-4, yy: 5.00e-6, zz: 1.25e-4}   # kg m
      stiffness: {EA: 1.00e+6, GJ: 80.0, EIy: 50.0, EIz: 1.25e+3}   # N, N m^2
      damping: 0.0                    # s
  - name: front
    root:
      parent: root
      s: 0.5                          # m: the root member's tip
      axes:                           # relative to the parent's local frame: +30 deg about z
        - [ 0.8660254037844387, 0.5, 0.0]
        - [-0.5, 0.8660254037844387, 0.0]
        - [ 0.0, 0.0, 1.0]
    length: 0.5
    elements: 10
    section: *table1
  - name: rear
    root:
      parent: root
      s: 0.5
      axes:                           # -30 deg about z
        - [0.8660254037844387, -0.5, 0.0]
        - [0.5, 0.8660254037844387, 0.0]
        - [0.0, 0.0, 1.0]
    length: 0.5
    elements: 10
    section: *table1
stations:
  split:     {member: root,  s: 0.5}
  front_tip: {member: front, s: 0.5}
  rear_tip:  {member: rear,  s: 0.5}
