# vinenav simulate scenario 'serpentine': overrides of the defaults of vinenav.sim.scenario
name: serpentine
vineyard:
  rows:
    count: 5
    length_m: 20.0
plan:
  kind: serpentine
  passes: 4
  speed_m_s: 0.6
