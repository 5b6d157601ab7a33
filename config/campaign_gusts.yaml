# Discrete-gust load campaign on the HALE wing in flight
# (config/hale_wing_flight.yaml: gravity, structural damping, the root
# incidence of its 1 g equilibrium at 25 m/s).  Each case starts from the
# static aeroelastic equilibrium and flies through one vertical 1-cosine
# gust of CS-25.341(a) shape and size, U_ds = U_ref F_g (H/107)^(1/6),
# over the gradient lengths H = 9..107 m, up and down, at two speeds:
# 5 x 2 x 2 = 20 cases.  NOT a certification analysis: CS-25 gusts are
# sized for transport aircraft; this 32 m span, 25 m/s HALE wing takes a
# flight profile alleviation factor F_g = 0.1 here to stay within
# moderate gust angles (U_ds = 0.64 m/s EAS at H = 107 m, 2.4 m/s true at
# the model's 20 km density).  Run (about 1 min on 2 cores):
#   strainbeam campaign config/campaign_gusts.yaml --out /tmp/gusts --workers 2
#   strainbeam envelope /tmp/gusts --station root.wing --pairs mx:my,mx:mz
# (the wing spans along body -y: root mx is its bending moment, my its torsion)
# Format: docs/campaigns.md.
name: hale_discrete_gusts
model: hale_wing_flight.yaml
loads: campaign_gusts_loads.yaml
analysis:
  type: transient
  duration: 6.0           # s: the longest gust (2H = 214 m) at 25 m/s takes 8.6 s to pass;
                          # the peak loads of H = 107 m come in its first half
  dt: 0.02                # s
  rho_inf: 0.9
  start: static           # from the static aeroelastic (1 g) equilibrium
matrix:
  speed:                  # m/s, freestream (air relative to the body, along -x)
    path: model.aero.freestream[0]
    values: [-22.0, -25.0]
  H:                      # m, gust gradient (a parameter of discrete_gust)
    values: [9.0, 30.0, 55.0, 80.0, 107.0]
  sign:                   # +1 up-gust, -1 down-gust
    values: [1.0, -1.0]
discrete_gust:
  path: loads.gusts[0]    # the entry whose length (2H) and amplitude (U_ds) it sets
  H: H
  altitude: 18288.0       # m (60 000 ft, the top of the U_ref table)
  F_g: 0.1
  airspeed: tas           # U_ds converted to true airspeed with the model's air density
  sign: sign
  start: 0.5
outputs:
  stations: [root.wing, mid, tip]
  gauges: [root_upper, root_lower]
  series: true
  series_every: 2
