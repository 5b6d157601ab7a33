# Source: Su & Cesnik (2011), Int. J. Solids Struct. 48, Sec. 3.2 and
# Eq. (71): F_z(t) = 0 for t < 0, A_F sin(omega_F t) for t >= 0 with
# A_F = 30 N, omega_F = 20 rad/s, a vertical force at the FRONT tip of the
# split beam (config/split_beam.yaml). Dead load (body-frame components):
# the paper says "vertical" and does not say the force follows the beam.
point_loads:
  - station: front_tip
    force: [0.0, 0.0, 30.0]     # N, amplitude A_F, body frame (z up)
    frame: body
    signal: {type: sine, omega: 20.0, phase: 0.0, t0: 0.0}   # rad/s, rad, s
