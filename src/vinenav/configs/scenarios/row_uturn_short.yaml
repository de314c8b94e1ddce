# vinenav simulate scenario 'row_uturn_short': overrides of the defaults of vinenav.sim.scenario
name: row_uturn_short
vineyard:
  rows:
    count: 3
    length_m: 6.0
plan:
  kind: serpentine
  passes: 2
  speed_m_s: 0.5
