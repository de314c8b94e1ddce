# A template for a Clearpath Husky with GNSS and an IMU (ROS 1 or ROS 2 recording). Copy it, put
# your topic names and mounts in, and run:
#   vinenav experiment --bag RUN.bag --robot my_husky.yaml --out report
# A role you leave out is detected by message type (and named in the plan); give "" to say the
# robot has no such sensor. Transforms are [parent, child, x, y, z, yaw, pitch, roll] in metres and radians
# (static_transform_publisher's order, frames first) and override the recording's /tf_static.
# Files: a path is relative to this file's folder; a bare name without .yaml (navsat_global,
# ekf_local, husky_wheel...) is one of vinenav's shipped configs, wherever this copy lives.
# Every file named here is checked before anything runs.
name: my_husky
topics:
  wheel_odom: /husky_velocity_controller/odom   # nav_msgs/Odometry of the base controller
  imu: /imu/data                                # sensor_msgs/Imu
  gnss: /navsat/fix                             # sensor_msgs/NavSatFix
static_transforms:
  - [base_link, imu_link, 0.19, 0.0, 0.149, 0.0, 0.0, 0.0]   # measure yours
  - [base_link, gps_link, -0.2, 0.0, 0.6, 0.0, 0.0, 0.0]     # the antenna's lever arm
# Frames that are base_link itself (no transform needed), e.g. an IMU reporting in base_link:
identity_frames: []
gnss:
  params: navsat_global           # shipped; every fix, GNSS odometry in the map frame (ekf_global)
  # datum: [lat_deg, lon_deg, alt_m]   # default: the first good fix
# camera: {intrinsics: [fx, fy, cx, cy], distortion: [k1, k2, p1, p2, k3]}   # without camera_info
# landmarks: reflectors.csv        # id,x_m,y_m,radius_m, for the LiDAR reference (with a scan)
# filters: {}                      # default: ekf_local and ekf_global (shipped, by name:
#                                  #   {ekf_local: ekf_local, ekf_global: ekf_global})
