# navsat_transform for the dual-EKF pattern: GNSS odometry in the map frame (the global filter's
# world frame), every fix used (its own covariance says how good it is).
world_frame: map
