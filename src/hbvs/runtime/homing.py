"""The controller as a library, for people with their own loop.

    from hbvs import HomingController
    ctl = HomingController(target_image, "camera.yaml")
    cmd = ctl.update(image, t)          # Command(v [m/s], w [rad/s], status, message)

Feed it every image with its time; send ``(cmd.v, cmd.w)`` to your robot; stop when
``cmd.status.terminal``. Every command is as safe as the ones ``hbvs run`` sends:

- finite, and within the wheel limits of the configuration's ``[robot]`` table (the same
  :meth:`~hbvs.robot.diffdrive.DiffDrive.limit` the loop applies: both wheels scaled alike, so
  the curvature is kept); a controller output that is not a finite number gives a zero command
  with status ``failed`` and says so;
- zero unless the status is ``running``: on an unusable image (too little texture, too few
  matches) the command is zero with status ``hold`` and the reason in ``cmd.message``.

What cannot be a camera image or a time is an :class:`~hbvs.core.errors.InputError` with a
message that says what was wrong: an image that is ``None``, not a numpy array, of another
shape than ``H x W``, ``H x W x 1``, ``H x W x 3`` (BGR) or ``H x W x 4`` (BGRA), of another
size than the calibration's, or of a dtype other than uint8, uint16 and float32/float64
(converted as :mod:`hbvs.core.imageio` documents: 16-bit over its full range, floats in
``[0, 1]``); a time that is not a finite number, that goes backwards, or that jumps more than
``max_gap_s`` past the previous one (the controller's state is stale then: call :meth:`reset`).
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from hbvs.config import SimConfig, resolve_config
from hbvs.control.base import Command, Status
from hbvs.control.factory import make_controller
from hbvs.core.camera import Camera
from hbvs.core.camera_files import load_camera
from hbvs.core.errors import ConfigError, InputError
from hbvs.core.imageio import check_image
from hbvs.core.measurement import Measurement
from hbvs.runtime.loop import controller_command, safe_command
from hbvs.vision.tracking import make_estimator


class HomingController:
    """Target image in, velocity commands out.

    Parameters
    ----------
    target_image : numpy.ndarray or path
        The image taken at the goal pose.
    camera : Camera or path
        The calibration (a :class:`~hbvs.core.camera.Camera` or a calibration file).
    config : SimConfig, dict or path, optional
        Controller, vision and robot settings (``[controller]``, ``[vision]``, ``[robot]``
        tables); defaults: the FOV homing controller, SIFT with homography epipoles, the
        e-puck's wheels.
    max_gap_s : float, optional
        Largest time between two updates, seconds (default: the configuration's
        ``loop.lost_timeout_s``); a longer gap is an :class:`~hbvs.core.errors.InputError`.

    Attributes
    ----------
    robot : DiffDrive
        The wheels whose limit every command respects.
    measurement : Measurement or None
        The last measurement.
    raw_command : Command or None
        The controller's last command before the wheel limit.
    """

    def __init__(
        self,
        target_image: np.ndarray | str | Path,
        camera: Camera | str | Path,
        config: SimConfig | dict[str, Any] | str | Path | None = None,
        max_gap_s: float | None = None,
    ) -> None:
        from hbvs.core.imageio import read_image

        if isinstance(config, SimConfig):
            self.config = config
        elif isinstance(config, dict):
            self.config = resolve_config(overrides=config)
        else:
            self.config = resolve_config(Path(config) if config is not None else None)
        self.camera = camera if isinstance(camera, Camera) else load_camera(Path(camera))
        target = (
            target_image if isinstance(target_image, np.ndarray) else read_image(Path(target_image))
        )
        self.estimator = make_estimator(target, self.camera, self.config.vision)
        self.controller = make_controller(
            self.config.controller,
            self.camera,
            self.config.robot.resolution(),
            self.config.robot.drive().limit,
        )
        self.robot = self.config.robot.drive()
        gap = self.config.loop.lost_timeout_s if max_gap_s is None else max_gap_s
        if not (isinstance(gap, int | float) and math.isfinite(gap) and gap > 0):
            raise ConfigError(f"max_gap_s must be a positive finite number of seconds, got {gap!r}")
        self.max_gap_s = float(gap)
        self.measurement: Measurement | None = None
        self.raw_command: Command | None = None
        self._last_t: float | None = None

    def update(self, image: np.ndarray, t: float) -> Command:
        """The command for one image taken at time ``t`` (seconds).

        Raises
        ------
        InputError
            The image or the time is unusable (see the module's notes).
        """
        t = self._check_time(t)
        image = check_image(image)
        h, w = image.shape[:2]
        if (w, h) != (self.camera.width, self.camera.height):
            raise InputError(
                f"the image is {w}x{h} but the calibration is for {self.camera.width}x"
                f"{self.camera.height}: calibrate at the resolution you run at"
            )
        self.measurement = self.estimator.measure(image, t)
        self._last_t = t
        self.raw_command = raw = controller_command(self.controller, self.measurement)
        (v, w_), problem = safe_command(raw, self.robot.limit)
        if problem:
            return Command.stop(Status.FAILED, problem)
        return replace(raw, v=v, w=w_)

    def _check_time(self, t: object) -> float:
        """``t`` as a float, or the InputError that says why it cannot be this update's time."""
        try:
            value = float(t)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            raise InputError(f"the time must be a number of seconds, got {t!r}") from None
        if not math.isfinite(value):
            raise InputError(f"the time must be a finite number of seconds, got {t!r}")
        last = self._last_t
        if last is not None and value < last:
            raise InputError(
                f"the time went backwards: {value:g} s after {last:g} s (give each image the "
                "time it was taken, from one monotonic clock)"
            )
        if last is not None and value - last > self.max_gap_s * (1 + 1e-9):  # rounding allowed
            raise InputError(
                f"the time jumped {value - last:g} s since the last image (at most "
                f"max_gap_s = {self.max_gap_s:g} s): the controller's state is stale; stop the "
                "robot and call reset() to start again"
            )
        return value

    def reset(self) -> None:
        """Start a new homing run with the same target (any time may follow)."""
        self.controller.reset()
        self._last_t = None
