"""Local features and matching: SIFT (default) or ORB, ratio test, mutual check, masks."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import cv2
import numpy as np
from pydantic import Field

from hbvs.core.imageio import to_grey
from hbvs.core.params import Params


class FeatureParams(Params):
    """How features are detected and matched."""

    detector: Literal["sift", "orb"] = Field("sift", description="SIFT (accurate) or ORB (fast)")
    max_features: int = Field(2000, ge=10, le=100_000, description="features kept per image")
    ratio: float = Field(0.8, gt=0, le=1, description="Lowe's ratio test (1 disables)")
    mutual: bool = Field(
        True, description="keep a pair only if each is the other's nearest neighbour"
    )
    min_features: int = Field(
        20, ge=4, le=100_000, description="fewer features than this: an image too bland"
    )


@dataclass(frozen=True)
class Features:
    """Keypoints and descriptors of one image.

    Attributes
    ----------
    points : numpy.ndarray
        Keypoint positions, N x 2 pixels (float64).
    descriptors : numpy.ndarray
        N x D descriptors (float32 for SIFT, uint8 for ORB).
    detector : str
        Which detector made them.
    """

    points: np.ndarray
    descriptors: np.ndarray
    detector: str

    def __len__(self) -> int:
        return len(self.points)

    def subset(self, keep: np.ndarray) -> Features:
        """The features where ``keep`` (a boolean mask or index array) selects."""
        return Features(self.points[keep], self.descriptors[keep], self.detector)


def make_detector(params: FeatureParams) -> cv2.Feature2D:
    """An OpenCV detector-descriptor for the parameters."""
    if params.detector == "sift":
        return cv2.SIFT_create(nfeatures=params.max_features)
    return cv2.ORB_create(nfeatures=params.max_features, fastThreshold=10)


def detect(
    image: np.ndarray,
    params: FeatureParams,
    mask: np.ndarray | None = None,
    detector: cv2.Feature2D | None = None,
) -> Features:
    """Detect and describe features of an image.

    Parameters
    ----------
    image : numpy.ndarray
        The image (grey or BGR, 8-bit).
    params : FeatureParams
        Detector choice and limits.
    mask : numpy.ndarray, optional
        8-bit mask of the image's size; features are kept only where it is non-zero.
    detector : cv2.Feature2D, optional
        A detector to reuse (made from ``params`` if not given).
    """
    grey = to_grey(image)
    det = detector if detector is not None else make_detector(params)
    keypoints, descriptors = det.detectAndCompute(grey, mask)
    if descriptors is None or not keypoints:
        width = 128 if params.detector == "sift" else 32
        dtype = np.float32 if params.detector == "sift" else np.uint8
        return Features(np.zeros((0, 2)), np.zeros((0, width), dtype), params.detector)
    points = np.array([kp.pt for kp in keypoints], dtype=np.float64)
    return Features(points, descriptors, params.detector)


@dataclass(frozen=True)
class Matches:
    """Correspondences between a query image (the target) and a train image (the current one).

    Attributes
    ----------
    target : numpy.ndarray
        Points in the target image, N x 2 pixels.
    current : numpy.ndarray
        The matching points in the current image, N x 2 pixels.
    distance : numpy.ndarray
        Descriptor distances, N.
    target_index, current_index : numpy.ndarray
        Indices of the matched features in the target's and the current image's features.
    """

    target: np.ndarray
    current: np.ndarray
    distance: np.ndarray
    target_index: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    current_index: np.ndarray = field(default_factory=lambda: np.zeros(0, int))

    def __len__(self) -> int:
        return len(self.target)


def _norm(detector: str) -> int:
    return cv2.NORM_L2 if detector == "sift" else cv2.NORM_HAMMING


class TargetMatcher:
    """Matches current features against the target's, with an index built once.

    For each current feature the two nearest target descriptors are found (brute force: exact
    and deterministic, unlike a randomised k-d tree), Lowe's ratio test keeps the distinctive
    ones, and the mutual check keeps a pair only if the target descriptor's own nearest current
    descriptor is that feature (searched for the candidate target descriptors only, which is
    cheap); so no target point is matched twice.

    Parameters
    ----------
    target : Features
        The target's features.
    params : FeatureParams
        Ratio and mutual-check settings.
    """

    def __init__(self, target: Features, params: FeatureParams) -> None:
        self.target = target
        self.params = params
        self._bf = cv2.BFMatcher(_norm(target.detector))
        self._index = cv2.BFMatcher(_norm(target.detector))
        if len(target) >= 2:
            self._index.add([target.descriptors])

    def match(self, current: Features) -> Matches:
        """Correspondences target -> current."""
        empty = Matches(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0))
        if len(self.target) < 2 or len(current) < 2:
            return empty
        ratio = self.params.ratio
        knn = self._index.knnMatch(current.descriptors, k=2)
        pairs = [
            (m.trainIdx, m.queryIdx, m.distance)
            for m, n in (p for p in knn if len(p) == 2)
            if ratio >= 1.0 or m.distance < ratio * n.distance
        ]
        if self.params.mutual and pairs:
            # mutual: the target descriptor's own nearest current descriptor must be this one
            # (searched for the candidate target descriptors only)
            cand = np.unique([p[0] for p in pairs])
            back = self._bf.match(self.target.descriptors[cand], current.descriptors)
            nearest = {int(cand[b.queryIdx]): b.trainIdx for b in back}
            pairs = [p for p in pairs if nearest.get(p[0]) == p[1]]
        if not pairs:
            return empty
        t, q, d = (np.array(v) for v in zip(*pairs, strict=True))
        return Matches(self.target.points[t], current.points[q], d.astype(float), t, q)


def match(target: Features, current: Features, params: FeatureParams) -> Matches:
    """Match target features to current features (see :class:`TargetMatcher`)."""
    return TargetMatcher(target, params).match(current)
