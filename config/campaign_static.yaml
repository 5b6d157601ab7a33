# A small static load campaign on the Su & Cesnik (2011) Table 1 cantilever
# (config/paper_table1.yaml): the tip force of paper_table1_loads.yaml
# swept in its lateral and vertical components (a 3 x 3 matrix), plus one
# explicit case.  Run:
#   strainbeam campaign config/campaign_static.yaml --out /tmp/static_campaign --workers 2
#   strainbeam envelope /tmp/static_campaign --pairs my:mz,fz:my
# Format: docs/campaigns.md.
name: table1_tip_forces
model: paper_table1.yaml
loads: paper_table1_loads.yaml
analysis: {type: static}
matrix:
  F_y:                                    # N, lateral (body y) tip force
    path: loads.point_loads[0].force[1]
    values: [-200.0, 0.0, 200.0]
  F_z:                                    # N, vertical (body z) tip force
    path: loads.point_loads[0].force[2]
    values: [-30.0, 0.0, 30.0]
cases:
  - id: soft_flap                         # a softer flapwise section, the paper's load
    values: {F_y: 200.0, F_z: 30.0}
    set:
      model.members[0].section.stiffness.EIy: 40.0
outputs:
  stations: [root.beam, mid, tip]
