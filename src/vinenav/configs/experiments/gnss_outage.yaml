# A 30 s canopy section blocks the sky: the fused filter must keep its error bounded on VO and
# wheels while the GPS-only filter is left with wheel odometry.
name: gnss_outage
scenario:
  preset: gnss_outage
  # The receiver has its RTK fix when the run starts (as in the thesis' field test).
  overrides: {sensors: {gnss: {fix_reacquire_s: 0.0}}}
seed: 0
# The simulator's Husky: its topics, the thesis' two filters plus the fused one, RTK-only GNSS.
robot: ../robots/husky_sim.yaml
re_lengths_m: [0.5, 1.0, 1.5]
alignments: [posyaw, se3]
