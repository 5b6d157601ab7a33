# Source: Su & Cesnik (2011), Int. J. Solids Struct. 48, Sec. 3.4 with
# Eq. (71): vertical tip force 100 sin(20 t) N (zero before t = 0) on the
# Table 2 composite cantilever (config/paper_table2.yaml); dead load.
point_loads:
  - station: tip
    force: [0.0, 0.0, 100.0]    # N, amplitude A_F, body frame
    frame: body
    signal: {type: sine, omega: 20.0}
