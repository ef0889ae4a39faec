"""hbvs: homography-based visual servoing for nonholonomic mobile robots."""

__version__ = "0.1.0"
