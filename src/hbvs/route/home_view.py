"""The last key's view for the homing: its features matched afresh in every frame.

While following, each key's view is the tracking front end (corners tracked from frame to
frame, re-anchored to the key now and then): quick, and precise enough to steer by. At the
route's end the homing needs the last key's pose to a fraction of a millimetre, and there the
tracked corners can mislead it. A last key that sees more than one surface (the wall ahead, the
floor's photograph under it, a side wall at a corner) lines them all up within a pixel near the
key, and the corners of the floor, many and well tracked, pull the fit: at the ``loop``'s end
(the arena's corner, seed 1) the tracking front end read 0.2 mm from the key while the robot
stood 4.1 mm and 0.14 deg away. The features front end (SIFT matched to the key in every frame,
the robust fit, the guarded refinement) read 3.1 mm and 0.12 deg there, and the homing on it
ends within 1 mm on every route shape. :func:`home_view` builds it; the route's sensor
registers to it once the follower homes (:attr:`~hbvs.route.progress.Phase.HOME`). It costs a
feature match per frame for the last few centimetres only.
"""

from __future__ import annotations

from hbvs.core.errors import InputError
from hbvs.route.folder import Route
from hbvs.route.sensor import ImageRegistrar
from hbvs.vision.estimator import Estimator


def home_view(route: Route, registrar: object, frontend: str = "features") -> Estimator | None:
    """The features front end on the route's last key image, for the homing; ``None`` with
    ``frontend="tracking"`` (``[route.follow] home_frontend``: home on the tracking view), without
    images (points fidelity), or when the image cannot be read now.
    """
    last = route.keys[-1]
    if frontend != "features" or not isinstance(registrar, ImageRegistrar) or last.image is None:
        return None
    try:
        image = route.image_of(last)
    except InputError:
        return None
    return Estimator(image, registrar.camera, registrar.params)
