# Load file of config/campaign_gusts.yaml (model config/hale_wing_flight.yaml): one vertical 1-cosine gust whose
# length and amplitude the campaign's discrete_gust block sets per case
# (CS-25.341(a) formula, docs/campaigns.md); the values here are
# placeholders.  The gust front passes the wing root at t = 0.5 s.
gusts:
  - type: one_minus_cosine
    length: 20.0          # m, full length 2H (set per case)
    amplitude: 1.0        # m/s (set per case)
    start: 0.5            # s
    direction: [0.0, 0.0, 1.0]
