"""Image sources, in one place: cameras (OpenCV specs, the e-puck's camera, a ROS 2 topic),
recorded frame folders and ROS 2 bags. Every source has ``read() -> (t, image)`` and
``close()``, and is a context manager.
"""
