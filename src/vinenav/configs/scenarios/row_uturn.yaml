# vinenav simulate scenario 'row_uturn': overrides of the defaults of vinenav.sim.scenario
name: row_uturn
vineyard:
  rows:
    count: 3
    length_m: 20.0
plan:
  kind: serpentine
  passes: 2
  speed_m_s: 0.5
