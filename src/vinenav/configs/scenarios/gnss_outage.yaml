# vinenav simulate scenario 'gnss_outage': overrides of the defaults of vinenav.sim.scenario
name: gnss_outage
vineyard:
  canopy_cover:
  - gap: 0
    x_start_m: 6.0
    x_end_m: 18.0
plan:
  kind: straight
  start_x_m: -4.0
  distance_m: 38.0
  speed_m_s: 0.4
