# Down one alley, a 180° headland U-turn into the next, back (the thesis' future work).
name: row_uturn
scenario: {preset: row_uturn}
seed: 0
filters:
  ekf_gps: ../thesis_ekf_gps.yaml
  ekf_vo: ../thesis_ekf_vo.yaml
  ekf_fused: ../fused.yaml
gnss_params: ../navsat_rtk.yaml
re_lengths_m: [0.5, 1.0, 1.5]
alignments: [posyaw, se3]
