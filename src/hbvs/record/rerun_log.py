"""Rerun recordings of a run (``--rerun FILE.rrd``): every step on one timeline, in one file.

:class:`RerunRecorder` is an observer (:mod:`hbvs.runtime.step`): it opens the file when the
run starts, logs each step as it happens and finishes the file however the run ends. Nothing
connects to the network and no viewer is started. The SDK streams to the file: what stays in
memory is a second of data at most and the file's index (:data:`FLUSH_TICK_S`), and each path
is a polyline of bounded length, so a long run costs no more per step than a short one. Open
the file with ``rerun FILE.rrd`` (the viewer that ships with the ``rerun`` extra).

Every step is logged on two timelines: ``step`` (the step number) and ``time`` (the step's
time, seconds). The entities:

=====================  ===========================================================  =========
entity                 what                                                         logged
=====================  ===========================================================  =========
``camera/image``       the camera image, as it came (grey or BGR, 8 bits)           each image
``camera/inliers``     the inlier matches in the current image, pixels              each fit
``camera/outline``     the target image's border mapped through the estimate        each fit
``camera/frame``       the image border (frames the view without images)            once
``target/image``       the target image                                             once
``target/inliers``     the same inliers in the target image, pixels                 each fit
``map/...``            seen from above (x right, z forward drawn up; metres):
``map/true/path``,     the true path so far and pose (simulation)                   each step
``map/true/pose``
``map/estimated/...``  the estimated path and pose (scaled by ``d_hat``)            each valid
``map/wall``,          the wall (simulation: the true one; a robot: at ``d_hat``)   once
``map/target``         and the target pose at the origin
``map/route``          a route run instead: the taught path, in the route's frame     once
``h13/measured``,      ``h13`` (pixels) and its reference (the seed law's           each valid
``h13/reference``      ``h13_ref``)
``h33/measured``,      ``h33`` and its reference (``h33_ref``)                      each valid
``h33/reference``
``wheels/v``,          what the wheels carry out (the log's v, w), m/s and rad/s      each step
``wheels/w``
``status``             the controller's status, message, phase and search mode      on change
``run/config``         the resolved configuration (TOML)                            once
=====================  ===========================================================  =========

A route run (:class:`~hbvs.runtime.step.MapFrame`) draws its map in the route's frame: the
taught path for the wall, the follower's estimate (teaching: the odometry) for the estimated
pose, the true pose moved into that frame.

Points in ``map`` are ``(x, -z)``: Rerun's 2-D views draw y downwards, so the target's forward
axis points up the screen. A path is one polyline of at most :data:`MAX_PATH_POINTS` points:
the older part is thinned as the run grows, so a step costs the same at the end of a long run.
"""

from __future__ import annotations

import importlib.metadata
import os
import uuid
from collections.abc import Iterable
from datetime import timedelta
from pathlib import Path
from typing import Any

import numpy as np

from hbvs.config import dump_config
from hbvs.core.errors import ConfigError
from hbvs.core.geometry import Pose
from hbvs.record.outputs import output_file
from hbvs.record.rerun_shapes import (
    COLOURS,
    LEVELS,
    MAX_PATH_POINTS,
    Trail,
    border,
    finite,
    heading_vector,
    inlier_mask,
    screen,
    status_text,
    target_outline,
    wall_ends,
)
from hbvs.runtime.step import RunInfo, Step

#: The rerun-sdk releases this writes for (the ``.rrd`` format is versioned), as in the
#: ``rerun`` extra of pyproject.toml: at least the first, below the second.
RERUN_RANGE = ((0, 41), (0, 42))
#: How the range reads in messages.
RERUN_SPEC = ">=0.41,<0.42"
#: How to get it.
INSTALL_HINT = "pip install 'hbvs[rerun]'"
#: File extensions ``--rerun`` writes.
RRD_SUFFIXES = (".rrd",)
#: Seconds between the SDK's writes of what was logged (it also writes every 2 MiB). Each
#: write adds about 330 bytes an entity to the file's index, which the SDK keeps in memory to
#: write at the end: with a longer tick than its 0.2 s that is 15 to 25 MB an hour of run (the
#: more with 640 x 480 images at 10 Hz, then under 0.3 % of the file: 0.3 MB a frame).
FLUSH_TICK_S = 1.0
#: Values of the ``RERUN`` environment variable that turn the SDK off.
RERUN_OFF = ("0", "false", "off", "no")


def _version(text: str) -> tuple[int, ...]:
    parts = []
    for piece in text.split(".")[:2]:
        digits = "".join(c for c in piece if c.isdigit())
        parts.append(int(digits) if digits else 0)
    return tuple(parts)


def require_rerun() -> None:
    """Refuse, in one line, a missing or unsuitable rerun-sdk, or one the environment turns off.

    Raises
    ------
    ConfigError
        rerun-sdk is not installed, is outside :data:`RERUN_SPEC`, or ``RERUN=off`` is set (the
        SDK would then write nothing).
    """
    try:
        found = importlib.metadata.version("rerun-sdk")
    except importlib.metadata.PackageNotFoundError:
        raise ConfigError(f"--rerun needs rerun-sdk{RERUN_SPEC}: {INSTALL_HINT}") from None
    low, high = RERUN_RANGE
    if not low <= _version(found) < high:
        raise ConfigError(
            f"--rerun needs rerun-sdk{RERUN_SPEC} (the .rrd format is versioned), found "
            f"{found}: {INSTALL_HINT}"
        )
    if os.environ.get("RERUN", "").strip().lower() in RERUN_OFF:
        raise ConfigError(
            "--rerun: the environment sets RERUN=off, which turns Rerun off (nothing would be "
            "written); unset it"
        )


def check_rerun_output(
    path: Path | str | None,
    *,
    overwrite: bool = False,
    inputs: Iterable[Path | str | None] = (),
    folders: Iterable[Path | str | None] = (),
    created: Iterable[Path | str | None] = (),
) -> Path:
    """Check ``--rerun FILE.rrd`` before any work; returns the path.

    An existing file is replaced only with ``overwrite`` (a recording is not lost by accident);
    the other checks are :func:`~hbvs.record.outputs.output_file`'s, with ``created`` the
    folders the command makes (its run folder). Collisions with the command's other outputs
    are :class:`~hbvs.record.plan.OutputPlan`'s to check.

    Raises
    ------
    ConfigError
        No suitable rerun-sdk (:func:`require_rerun`), a bad path, an input, or an existing
        file without ``overwrite``.
    """
    require_rerun()
    return output_file(
        path,
        "--rerun",
        RRD_SUFFIXES,
        inputs=inputs,
        folders=folders,
        created=[c for c in created if c is not None],
        overwrite=overwrite,
    )


def blueprint(rrb: Any) -> Any:
    """The layout the file opens with: the images; the map and the status; the plots."""
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial2DView(origin="camera", name="camera"),
                rrb.Spatial2DView(origin="target", name="target"),
            ),
            rrb.Vertical(
                rrb.Spatial2DView(origin="map", name="from above (x right, z up)"),
                rrb.TextLogView(origin="status", name="status"),
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="h13", name="h13 (px)"),
                rrb.TimeSeriesView(origin="h33", name="h33"),
                rrb.TimeSeriesView(origin="wheels/v", name="v (m/s)"),
                rrb.TimeSeriesView(origin="wheels/w", name="w (rad/s)"),
            ),
        ),
    )


class RerunRecorder:
    """An observer that writes a run to a Rerun ``.rrd`` file as it goes.

    Parameters
    ----------
    path : path
        The file (checked beforehand with :func:`check_rerun_output`); written from
        :meth:`start` on, finished by :meth:`close`.
    max_path_points : int
        Most points of each path's polyline.
    """

    def __init__(self, path: Path | str, max_path_points: int = MAX_PATH_POINTS) -> None:
        self.path = Path(path)
        self.max_path_points = max_path_points
        self._rr: Any = None
        self._rrb: Any = None
        self._rec: Any = None
        self._info: RunInfo | None = None
        self._size = (0, 0)
        self._status = ""
        self._true = Trail(max_path_points)
        self._estimated = Trail(max_path_points)

    def start(self, run: RunInfo) -> None:
        """Load the SDK; the file is opened at the first step (a run that fails before it
        leaves no file, and an existing one as it was).
        """
        require_rerun()
        import rerun as rr
        import rerun.blueprint as rrb

        self._rr, self._rrb, self._info = rr, rrb, run
        cam, target = run.camera, run.target_image
        self._size = (
            (target.shape[1], target.shape[0]) if target is not None else (cam.width, cam.height)
        )

    def _open(self, run: RunInfo) -> None:
        """Open the file and log what does not change: the target, the wall, the layout."""
        rr = self._rr
        batches = rr.ChunkBatcherConfig(flush_tick=timedelta(seconds=FLUSH_TICK_S))
        rec = rr.RecordingStream(
            "hbvs", recording_id=uuid.uuid4(), default_enabled=True, batcher_config=batches
        )
        if not rr.is_enabled(rec):
            raise ConfigError("--rerun: the Rerun SDK is turned off (RERUN=off?); unset it")
        rec.save(self.path, default_blueprint=blueprint(self._rrb))
        self._rec = rec
        if run.target_image is not None:
            rec.log("target/image", self._image(run.target_image), static=True)
        frame = border(run.camera.width, run.camera.height)
        radius = rr.Radius.ui_points(1.0)
        rec.log(
            "camera/frame",
            rr.LineStrips2D([frame], colors=COLOURS["frame"], radii=radius),
            static=True,
        )
        self._log_map_statics(run)
        self._log_styles(run.simulated)
        rec.log("run/config", rr.TextDocument(dump_config(run.config)), static=True)

    def _image(self, image: np.ndarray) -> Any:
        """An image as Rerun takes it, without re-encoding (grey, BGR or BGRA, 8 bits)."""
        rr = self._rr
        if image.ndim == 3 and image.shape[2] == 1:
            image = image[:, :, 0]
        if image.ndim == 2:
            return rr.Image(image, color_model="L")
        return rr.Image(image, color_model="BGR" if image.shape[2] == 3 else "BGRA")

    def _log_map_statics(self, run: RunInfo) -> None:
        rr, rec, cfg = self._rr, self._rec, run.config
        if run.frame is not None:
            strips = [[screen(x, z) for x, z in line] for line in run.frame.lines]
            if strips:
                thick = rr.Radius.ui_points(2.0)
                rec.log(
                    "map/route",
                    rr.LineStrips2D(strips, colors=COLOURS["wall"], radii=thick),
                    static=True,
                )
            return
        scene = cfg.scene
        d = scene.wall_distance_m if run.simulated else cfg.controller.wall_distance_estimate_m
        ends = [screen(x, z) for x, z in wall_ends(d, scene.wall_tilt_deg, scene.wall_width_m)]
        thick = rr.Radius.ui_points(3.0)
        rec.log(
            "map/wall", rr.LineStrips2D([ends], colors=COLOURS["wall"], radii=thick), static=True
        )
        rec.log(
            "map/target",
            rr.Arrows2D(
                origins=[(0.0, 0.0)],
                vectors=[heading_vector(0.0)],
                colors=COLOURS["target"],
                radii=rr.Radius.ui_points(1.5),
                labels="target",
            ),
            static=True,
        )

    def _log_styles(self, simulated: bool) -> None:
        """Colours, sizes and names, once: a step then logs only its numbers (cheaper)."""
        rr, rec = self._rr, self._rec
        ui = rr.Radius.ui_points
        for entity in ("camera/inliers", "target/inliers"):
            dots = rr.Points2D.from_fields(colors=COLOURS["inlier"], radii=ui(2.0))
            rec.log(entity, dots, static=True)
        outline = rr.LineStrips2D.from_fields(colors=COLOURS["outline"], radii=ui(1.5))
        rec.log("camera/outline", outline, static=True)
        for name in ("true", "estimated") if simulated else ("estimated",):
            path = rr.LineStrips2D.from_fields(colors=COLOURS[name], radii=ui(1.0))
            rec.log(f"map/{name}/path", path, static=True)
            pose = rr.Arrows2D.from_fields(colors=COLOURS[name], radii=ui(2.0))
            rec.log(f"map/{name}/pose", pose, static=True)
        styles = {
            "h13/measured": ("h13", COLOURS["true"]),
            "h13/reference": ("h13_ref", COLOURS["reference"]),
            "h33/measured": ("h33", COLOURS["true"]),
            "h33/reference": ("h33_ref", COLOURS["reference"]),
            "wheels/v": ("v applied", COLOURS["estimated"]),
            "wheels/w": ("w applied", COLOURS["estimated"]),
        }
        for entity, (name, colour) in styles.items():
            rec.log(entity, rr.SeriesLines(names=name, colors=colour), static=True)

    def step(self, view: Step) -> None:
        """Log one step: image, matches, outline, paths, h13/h33, v/w and the status."""
        if self._info is None:  # not started, or closed
            return
        if self._rec is None:
            self._open(self._info)
        rr, rec = self._rr, self._rec
        rec.set_time("step", sequence=int(view.k))
        rec.set_time("time", duration=float(view.t))
        if view.image is not None:  # the frame of this step (a step's sight is its own)
            rec.log("camera/image", self._image(view.image))
        self._log_estimate(view.estimate)
        self._log_paths(view)
        m, tel = view.measurement, view.command.telemetry
        for entity, value in (
            ("h13/measured", m.h13 if m.valid else None),
            ("h13/reference", tel.get("h13_ref")),
            ("h33/measured", m.h33 if m.valid else None),
            ("h33/reference", tel.get("h33_ref")),
            ("wheels/v", view.applied[0]),
            ("wheels/w", view.applied[1]),
        ):
            if finite(value):
                rec.log(entity, rr.Scalars(float(value)))
        text = status_text(view.command)
        if text != self._status:
            self._status = text
            rec.log("status", rr.TextLog(text, level=LEVELS.get(view.command.status, "INFO")))

    def _log_estimate(self, estimate: Any) -> None:
        """The inliers in both images and the target's outline in the current one."""
        if estimate is None or self._info is None:
            return
        rr, rec, cam = self._rr, self._rec, self._info.camera
        mask = inlier_mask(estimate)
        if mask is not None:
            current = cam.distort_points(estimate.matches.current[mask])
            target = cam.distort_points(estimate.matches.target[mask])
            rec.log("camera/inliers", rr.Points2D(current))
            rec.log("target/inliers", rr.Points2D(target))
        H = getattr(estimate, "H_pixels", None)
        if H is not None and (outline := target_outline(self._size, cam, H)) is not None:
            rec.log("camera/outline", rr.LineStrips2D([outline]))

    def _log_paths(self, view: Step) -> None:
        """The true and the estimated path so far, and the poses now."""
        assert self._info is not None
        poses: list[tuple[str, Trail, Pose]] = []
        frame = self._info.frame
        if view.truth is not None:
            truth = view.truth if frame is None else frame.truth(view.truth)
            poses.append(("true", self._true, truth))
        if frame is not None:
            estimate = frame.estimate(view)
            if estimate is not None and all(map(finite, (estimate.x, estimate.z, estimate.phi))):
                poses.append(("estimated", self._estimated, estimate))
        else:
            ps = view.measurement.pose_scaled if view.measurement.valid else None
            if ps is not None and all(map(finite, (ps.x_over_d, ps.z_over_d, ps.phi))):
                d_hat = self._info.config.controller.wall_distance_estimate_m
                poses.append(("estimated", self._estimated, ps.in_metres(d_hat)))
        rr, rec = self._rr, self._rec
        for name, trail, pose in poses:
            here = screen(pose.x, pose.z)
            rec.log(f"map/{name}/path", rr.LineStrips2D([trail.add(*here)]))
            arrow = rr.Arrows2D(origins=[here], vectors=[heading_vector(pose.phi)])
            rec.log(f"map/{name}/pose", arrow)

    def close(self) -> None:
        """Finish the file (its index is written at the end); a second call does nothing."""
        rec, self._rec, self._info = self._rec, None, None
        if rec is not None:
            rec.flush()
            rec.disconnect()
