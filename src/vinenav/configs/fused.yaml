# Everything at once: wheel odometry, GPS-RTK positions, visual odometry (its twist, so that its
# drifting frame does not fight the GPS) and IMU orientation.
# Noise (issue #17): chosen on the simulated gnss_outage and thesis_replica experiments, seeds 0-3
# only (candidates were compared on subsets of them: gnss_outage 0-3, thesis_replica 0-3), by
# comparing each source's reported covariance with its error against the simulator's
# truth (NEES, seed 0 of gnss_outage) and then the ATE / outage error of a few candidate settings.
# Checked on seeds 4-11 (not fitted; benchmarks/bench_fused_sweep.py, README "Fused filter"):
# issue #17's goal (fused ATE <= 1.1x the best single filter, in-outage max error <= ekf_vo's)
# is NOT met on them, nor on every tuning seed. The *_covariance_scale keys are vinenav's
# factors on the covariances the messages report (pose, twist, acceleration); robot_localization
# ignores them.
# robot_localization parameters (ROS 2 layout); load with `vinenav fuse BAG --params <this file>`.
# Diagonals of process_noise_covariance and initial_estimate_covariance: SPEC.md §5
# (state order x y z roll pitch yaw vx vy vz vroll vpitch vyaw ax ay az).
fused_ekf:
    ros__parameters:
        filter_type: ekf
        frequency: 30.0
        sensor_timeout: 0.1
        # Live (`vinenav node`), the visual odometry reaches the filter late by its tracking time
        # (0.1-0.45 s in `make live-demo` on a loaded 2-core machine): keep 1 s of history and
        # rewind for a late message instead of fusing it into a newer state. Offline the
        # messages come in stamp order and none is late: no effect there.
        smooth_lagged_data: true
        history_length: 1.0
        # Planar: no sensor here measures z or vz, and in 3-D mode the unmeasured vertical states
        # drift (metres within seconds on a simulated 9 m run); the thesis compares positions only.
        two_d_mode: true
        map_frame: map
        odom_frame: odom
        base_link_frame: base_link
        world_frame: odom
        odom0: /odometry/wheel
        # Wheels give the lateral velocity (0: no side slip) and the yaw rate only: their forward
        # speed is biased by slip (+0.008 m/s at 0.4 m/s on gnss_outage seed 0) and would pull
        # the visual odometry's, which does not slip (outage max error 0.23 m with it, seed 0).
        odom0_config: [false, false, false,
                       false, false, false,
                       false, true,  false,
                       false, false, true,
                       false, false, false]
        # Twist x0.01: the reported yaw-rate sigma is 0.030 rad/s, the error against the truth
        # 8e-5 rad/s on straight rows (gnss_outage seed 0); 0.01 keeps room for slip in turns.
        odom0_covariance_scale: [1.0, 0.01, 1.0]
        odom0_differential: false
        odom0_relative: false
        odom1: /odometry/gps
        odom1_config: [true,  true,  false,
                       false, false, false,
                       false, false, false,
                       false, false, false,
                       false, false, false]
        odom1_differential: false
        odom1_relative: false
        # Pose x16: per fix the error against the truth is 1.33x the reported sigma (NEES 3.5 for
        # 2 dof, gnss_outage seed 0), and it is correlated over seconds (the antenna lever arm is
        # removed with the IMU yaw, whose error wanders by 1-5 degrees), which a filter fusing
        # every 0.2 s fix as independent would trust far too much; x16 gave the lowest ATE of
        # x1.6 / x4 / x16 (thesis_replica 0-1, gnss_outage 0 and 2). Then x32, with the IMU's
        # x1e4 below, from x4 / x16 / x32 / x64 / x128 / x256 / x1024 (with IMU x1e2 - x1e5 and
        # other scales: 29 settings on thesis_replica 0-3, the best 5 also on gnss_outage 0-3):
        # worst seed's ratio to the best single filter (ATE or in-outage max error) 2.47 against
        # 2.95 for x16 / x1e5 (x32 alone: 2.44, with higher mean ratios); x64 and up help the
        # short thesis run and hurt the outage. Neither meets issue #17's goal (README).
        # Now x16: the GNSS odometry's covariance carries the IMU orientation's uncertainty
        # through the antenna lever arm (odometry/gnss.py), which doubles the reported variance
        # of the RTK fixes (mean NEES 4.98 -> 2.32 and 3.22 -> 1.48 for 2 dof on
        # tests/odometry/test_source_consistency.py's runs), so x16 of it is the x32 chosen above;
        # not re-chosen on the tuning seeds.
        odom1_covariance_scale: [16.0, 1.0, 1.0]
        odom2: /odometry/vo
        odom2_config: [false, false, false,
                       false, false, false,
                       true,  true,  false,
                       false, false, true,
                       false, false, false]
        # Twist x2: VO's twist covariance is its frame registration's (sigma^2 (J'WJ)^-1 / dt^2);
        # its NEES against the simulator's true velocity is 5.5 (linear) / 4.4 (angular) on
        # thesis_straight for 3 expected (odometry/visual, README), so x2 makes it consistent.
        # (The earlier 2 x pose covariance / dt^2 overstated it ~2500x in variance and needed
        # x4e-4, which gave the same effective sigma of ~0.02 m/s.)
        odom2_covariance_scale: [1.0, 2.0, 1.0]
        odom2_differential: false
        odom2_relative: false
        imu0: /imu/data
        imu0_config: [false, false, false,
                      true,  true,  true,
                      false, false, false,
                      false, false, false,
                      false, false, false]
        imu0_differential: false
        imu0_relative: false
        imu0_remove_gravitational_acceleration: false
        # Orientation x1e5: the IMU yaw error wanders slowly (-1.4 degrees mean, 1.6 degrees std,
        # up to 4.8 degrees, gnss_outage seeds 0-1) against its reported 2 degrees; fused at
        # 100 Hz as independent it dragged the heading (outage max error 0.085 m at x1, 0.023 m
        # at x1e5, seed 0); the yaw now follows the wheel and VO yaw rates between GNSS fixes.
        # x1e4 rather than x1e5: the first IMU message sets the yaw's initial variance, and at
        # x1e5 the first GNSS fixes swung the heading by up to 26 degrees (thesis_replica seed 0,
        # a 0.06 m error in the first second); chosen with the GNSS x32 above (same seeds).
        imu0_covariance_scale: [1.0e+4, 1.0, 1.0]
        # Process noise: x, y 1e-5 (GNSS corrects only slow drift), yaw 1e-6 and vyaw 1e-3
        # (heading integrated from the yaw rates): chosen from 1e-3/1e-4/1e-5 (x, y) and
        # 1e-4/1e-6/1e-8 (yaw) on the ATE of gnss_outage 0-3 and thesis_replica 0-3; the rest is
        # thesis filter 1.
        process_noise_covariance: [1e-05, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                    0.0, 1e-05, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                    0.0, 0.0, 0.001, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                    0.0, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                    0.0, 0.0, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                    0.0, 0.0, 0.0, 0.0, 0.0, 1e-06, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0,
                                    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 0.0,
                                    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.001, 0.0, 0.0, 0.0,
                                    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.3, 0.0, 0.0,
                                    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.3, 0.0,
                                    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.3]
        initial_estimate_covariance: [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                    0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                    0.0, 0.0, 1e-9, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                    0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                    0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                    0.0, 0.0, 0.0, 0.0, 0.0, 1e-9, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0,
                                    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0,
                                    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0,
                                    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0,
                                    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
