# Down one alley, a 180° headland U-turn into the next, back (the thesis' future work).
name: row_uturn
scenario: {preset: row_uturn}
seed: 0
# The simulator's Husky: its topics, the thesis' two filters plus the fused one, RTK-only GNSS.
robot: ../robots/husky_sim.yaml
re_lengths_m: [0.5, 1.0, 1.5]
alignments: [posyaw, se3]
