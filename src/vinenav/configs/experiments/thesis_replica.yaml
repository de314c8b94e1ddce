# The thesis experiment (SPEC.md §8), reproduced in the simulated vineyard: 9 m straight at 0.4 m/s
# past three reflective landmarks 3 m apart; the thesis' two filters plus the fused one.
name: thesis_replica
scenario:
  preset: thesis_straight
  # The thesis drove only once the receiver reported an RTK fix: no convergence period here.
  overrides: {sensors: {gnss: {fix_reacquire_s: 0.0}}}
seed: 0
# The simulator's Husky: its topics, the thesis' two filters plus the fused one, RTK-only GNSS.
robot: ../robots/husky_sim.yaml
re_lengths_m: [0.5, 1.0, 1.5]
alignments: [posyaw, se3]
