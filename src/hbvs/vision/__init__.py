"""Vision front end: features, matching, homography, epipoles, estimator."""
