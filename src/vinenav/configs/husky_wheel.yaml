# Wheel odometry of a Clearpath Husky A200 (vinenav wheel-odom --config configs/husky_wheel.yaml).
# Geometry: Clearpath's husky_control defaults (wheel radius, separation, skid-steer multiplier).
# Noise: variance of each side's travel per metre (m²/m), heading variance per radian turned
# (rad²/rad), wheel-speed 1-σ as a fraction of speed plus a floor (m/s).
wheel_radius_m: 0.1651
wheel_separation_m: 0.5708
wheel_separation_multiplier: 1.875
wheel_radius_multiplier: 1.0
left_joints: [front_left_wheel, rear_left_wheel]
right_joints: [front_right_wheel, rear_right_wheel]
ticks_per_revolution: null
frame_id: odom
child_frame_id: base_link
distance_noise_m2_per_m: 1.0e-4
turn_noise_rad2_per_rad: 1.0e-3
speed_noise_fraction: 0.05
speed_noise_floor_m_s: 0.01
lateral_velocity_variance: 1.0e-3
unobserved_variance: 1.0e+6
initial_variance: 1.0e-9
