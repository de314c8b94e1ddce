# The simulator's Clearpath Husky (what `vinenav simulate` records and `make demo` runs on).
# Its sensor mounts are in the recording's /tf_static; the reflector map is BAG/landmarks.csv.
name: husky_sim
topics:
  joint_states: /wheel/joint_states
  imu: /imu/data
  gnss: /gps/fix
  rgb: /camera/color/image_raw
  depth: /camera/aligned_depth_to_color/image_raw
  camera_info: /camera/color/camera_info
  scan: /scan
  ground_truth: /ground_truth/odom
wheel_params: ../husky_wheel.yaml
gnss:
  params: ../navsat_rtk.yaml
filters:
  ekf_gps: ../thesis_ekf_gps.yaml
  ekf_vo: ../thesis_ekf_vo.yaml
  ekf_fused: ../fused.yaml
