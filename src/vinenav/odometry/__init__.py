"""Odometry front-ends: motion of base_link from wheel encoders, GNSS and the RGB-D camera."""
