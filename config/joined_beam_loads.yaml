# Source: Su & Cesnik (2011), Int. J. Solids Struct. 48, Sec. 3.3 and
# Eq. (71): F_z(t) = 0 for t < 0, A_F sin(omega_F t) for t >= 0 with
# A_F = 60 N, omega_F = 20 rad/s, vertical, at the common tip of the joined
# beam (config/joined_beam.yaml). Applied to the front member's tip node
# (welded to the rear tip, so it loads the joint). Dead load.
point_loads:
  - station: front_tip
    force: [0.0, 0.0, 60.0]     # N, amplitude A_F, body frame (z up)
    frame: body
    signal: {type: sine, omega: 20.0, phase: 0.0, t0: 0.0}   # rad/s, rad, s
