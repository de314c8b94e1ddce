# vinenav simulate scenario 'thesis_straight': overrides of the defaults of vinenav.sim.scenario
name: thesis_straight
duration_s: 22.5
plan:
  kind: straight
  speed_m_s: 0.4
  distance_m: 9.0
