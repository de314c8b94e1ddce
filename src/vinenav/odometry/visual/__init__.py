"""RGB-D visual odometry, frame-to-map in the manner of RTAB-Map's F2M (see :mod:`.tracker`)."""
