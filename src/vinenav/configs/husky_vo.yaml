# Visual odometry in vinenav node (--vo-params configs/husky_vo.yaml): the simulated Husky's
# RealSense D435i-like camera. The topics it reads, the frames of odometry/vo, and the tracker's
# settings: any field of vinenav vo's tracker (VoOptions: features, max_features, depth_noise_per_m2,
# rolling_shutter_readout...) may be given here; those not given keep vinenav vo's defaults, so the
# node publishes what `vinenav vo` computes offline on the same frames.
rgb_topic: /camera/color/image_raw
depth_topic: /camera/aligned_depth_to_color/image_raw
camera_info_topic: /camera/color/camera_info
odom_frame: odom
base_frame: base_link
max_pair_diff_s: 0.02  # colour/depth stamps further apart make no frame (as vinenav vo)
max_pending: 4  # frames (0.27 s) waiting while the worker tracks one; full: the oldest is dropped
features: gftt-brief
depth_noise_per_m2: 0.01  # D435: sigma = 0.01 z^2 m (the simulator's camera)
