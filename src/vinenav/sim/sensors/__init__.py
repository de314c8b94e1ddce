"""Sensor models, one module each: wheel encoders, IMU, GNSS, LiDAR, RGB-D camera, mounts.

Each model takes its scenario spec and its own :class:`numpy.random.Generator` and turns the true
vehicle state (and, for ray-cast sensors, the PyBullet world) into one vinenav message.
"""
