# Source: a demo load for config/hale_wing.yaml chosen for this project (not
# from a paper): a vertical tip force of 20 N amplitude at 1 rad/s, below the
# wing's first flap frequency (about 2.24 rad/s), as a dead load in the body
# frame (z up), on top of the wing's own weight (gravity is in the model).
point_loads:
  - station: tip
    force: [0.0, 0.0, 20.0]     # N, body frame
    moment: [0.0, 0.0, 0.0]     # N m
    frame: body
    signal: {type: sine, omega: 1.0, phase: 0.0, t0: 0.0}   # rad/s, rad, s
