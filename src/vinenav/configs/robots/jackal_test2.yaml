# The Clearpath Jackal of robot_localization's regression recording test2.bag (ROS 1, 61 s):
# wheel odometry from its base controller (nav_msgs/Odometry) and an IMU in base_link.
# No GNSS, camera or LiDAR: the local filter runs, the global one is skipped, and there is no
# ground truth. The filter is robot_localization's own test configuration for this bag
# (configs/jackal_ekf_local.yaml); shipped configurations are named bare, without .yaml.
name: jackal_test2
topics:
  wheel_odom: /jackal_velocity_controller/odom
  imu: /imu/data
filters:
  ekf_local: jackal_ekf_local
  ekf_global: ekf_global
