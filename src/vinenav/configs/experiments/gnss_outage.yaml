# A 30 s canopy section blocks the sky: the fused filter must keep its error bounded on VO and
# wheels while the GPS-only filter is left with wheel odometry.
name: gnss_outage
scenario:
  preset: gnss_outage
  # The receiver has its RTK fix when the run starts (as in the thesis' field test).
  overrides: {sensors: {gnss: {fix_reacquire_s: 0.0}}}
seed: 0
filters:
  ekf_gps: ../thesis_ekf_gps.yaml
  ekf_vo: ../thesis_ekf_vo.yaml
  ekf_fused: ../fused.yaml
gnss_params: ../navsat_rtk.yaml
re_lengths_m: [0.5, 1.0, 1.5]
alignments: [posyaw, se3]
