# Source: Su & Cesnik (2011), Int. J. Solids Struct. 48, Eq. (71):
# F_z(t) = 0 for t < 0, A_F sin(omega_F t) for t >= 0, A_F = 30 N,
# omega_F = 20 rad/s, vertical (body z) dead force at the tip of the
# Table 1 cantilever (config/paper_table1.yaml). The paper applies it to the
# split beam of Sec. 3.2; here on the single cantilever.
point_loads:
  - station: tip
    force: [0.0, 0.0, 30.0]     # N, amplitude A_F, body frame
    frame: body
    signal: {type: sine, omega: 20.0, phase: 0.0, t0: 0.0}   # rad/s, rad, s
