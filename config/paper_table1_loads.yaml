# Source: Su & Cesnik (2011), Int. J. Solids Struct. 48, Sec. 3.1 and Fig. 6:
# static tip force on the Table 1 cantilever (config/paper_table1.yaml) with
# zero axial component, lateral F_y = 200 N and vertical F_z = 30 N.
# The paper does not say whether the force follows the beam; it is applied
# here as a dead load (components fixed in the body frame).
point_loads:
  - station: tip
    force: [0.0, 200.0, 30.0]   # N, body frame
    frame: body
