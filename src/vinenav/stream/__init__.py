"""The streaming core: messages in arrival order in; filtered odometry, TF and diagnostics out.

One transport-free object (:class:`~vinenav.stream.core.StreamCore`) serves the live ROS 1 node
(``vinenav node``) and the offline replay of recordings (``vinenav fuse``), so the two cannot drift
apart. :mod:`~vinenav.stream.pacing` releases a live run's messages on a smooth simulated clock
(``vinenav simulate --live --rate auto``). ``stream`` imports ``fusion`` and ``types``, never a
transport, a file format or ROS.
"""
