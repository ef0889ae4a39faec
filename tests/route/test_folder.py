"""Route folders: written and read back whole; every damaged or foreign one refused in one
line before anything moves; a missing key image left out with a warning."""

from __future__ import annotations

import json
import math
import os

import cv2
import numpy as np
import pytest

from hbvs.core.camera import Camera
from hbvs.core.errors import HbvsWarning, InputError
from hbvs.core.geometry import Pose
from hbvs.route.folder import (
    ROUTE_FILE,
    Key,
    Route,
    key_image_name,
    read_route,
    route_document,
    write_route,
)

from ..support import hbvs_warnings

CAMERA = Camera.from_fov(64, 48, 60.0)


def _route(folder, images=True, n=3):
    (folder / "keys").mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(0)
    keys = []
    for i in range(n):
        name = None
        if images:
            name = key_image_name(i)
            cv2.imwrite(str(folder / name), rng.integers(0, 255, (48, 64), dtype=np.uint8))
        keys.append(
            Key(
                index=i,
                pose=Pose(0.0, 0.1 * i, math.radians(5 * i)),
                s_m=0.1 * i,
                image=name,
                planes=(np.array([0.0, 0.0, 1.0 + i]), np.array([0.0, 2.5, 0.0])),
                H_from_previous=None if i == 0 else np.eye(3) * (1 + i),
                reason="start" if i == 0 else "distance",
                truth=Pose(1.0, 0.1 * i - 0.5, math.radians(5 * i)),
            )
        )
    path = np.column_stack([np.zeros(5), np.linspace(0, 0.2, 5), np.linspace(0, 0.17, 5)])
    route = Route(tuple(keys), path, CAMERA, {"kind": "simulation"}, 4.0, path + 1.0, folder)
    write_route(folder, route)
    return route


def test_a_route_is_read_back_as_it_was_written(tmp_path):
    written = _route(tmp_path)
    read = read_route(tmp_path)
    assert len(read.keys) == 3 and read.skipped == ()
    for a, b in zip(written.keys, read.keys, strict=True):
        assert (a.index, a.image, a.reason) == (b.index, b.image, b.reason)
        assert b.pose == pytest.approx(a.pose) and b.truth == pytest.approx(a.truth)
        assert len(b.planes) == 2 and b.plane == pytest.approx(a.plane)
        assert (b.H_from_previous is None) == (a.H_from_previous is None)
    assert read.path == pytest.approx(written.path, abs=1e-6)
    assert read.path_truth == pytest.approx(written.path_truth, abs=1e-6)
    assert read.camera.K == pytest.approx(CAMERA.K)
    assert read.teach_time_s == 4.0 and read.length_m == pytest.approx(0.2)
    assert read.image_of(read.keys[1]).shape == (48, 64)
    assert not list(tmp_path.glob(".*.tmp"))  # replaced whole


def _damage(tmp_path, change):
    _route(tmp_path)
    doc = json.loads((tmp_path / ROUTE_FILE).read_text())
    change(doc)
    (tmp_path / ROUTE_FILE).write_text(json.dumps(doc))


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda d: d.update(format="other"), "not an hbvs route"),
        (lambda d: d.update(version=9), "version 9; this hbvs reads 1"),
        (lambda d: d.update(keys=[]), "no keys: teach a route that moves"),
        (lambda d: d["keys"][1]["pose"].update(x_m="a"), "key 1.pose: x_m must be a finite"),
        (lambda d: d["keys"][0].update(s_m=math.inf), "s_m must be a finite"),
        (lambda d: d["keys"][2].update(planes=[[1, 2]]), r"planes\[0\] must be finite"),
        (lambda d: d["keys"][1].update(image="../outside.png"), "outside the route folder"),
        (lambda d: d["path"].update(x_m=[0.0]), "lists of one length"),
        (lambda d: d.update(teach_time_s=None), "teach_time_s must be a finite number"),
        (lambda d: d.update(teach_time_s=-5), "teach_time_s = -5 s cannot be negative"),
        (lambda d: d["keys"][1]["pose"].update(x_m=1e300), "x_m = 1e.300 is beyond any route"),
        (lambda d: d["path"]["z_m"].__setitem__(0, -2e5), "path holds a number beyond any"),
    ],
)
def test_a_damaged_route_file_is_one_line(tmp_path, change, match):
    _damage(tmp_path, change)
    before = sorted(os.listdir(tmp_path))
    with pytest.raises(InputError, match=match):
        read_route(tmp_path)
    assert sorted(os.listdir(tmp_path)) == before


def test_no_folder_a_file_no_route_file_or_broken_json_are_each_one_line(tmp_path):
    with pytest.raises(InputError, match="does not exist: teach one first"):
        read_route(tmp_path / "none")
    (tmp_path / "f").write_text("x")
    with pytest.raises(InputError, match="is a file"):
        read_route(tmp_path / "f")
    with pytest.raises(InputError, match=r"no route\.json in it"):
        read_route(tmp_path)
    (tmp_path / ROUTE_FILE).mkdir()
    with pytest.raises(InputError, match=r"its route\.json is not a file: teach the route again"):
        read_route(tmp_path)
    (tmp_path / ROUTE_FILE).rmdir()
    (tmp_path / ROUTE_FILE).write_text("{not json")
    with pytest.raises(InputError, match="damaged"):
        read_route(tmp_path)


def test_a_missing_or_wrong_sized_key_image_is_left_out_with_a_warning(tmp_path):
    _route(tmp_path)
    (tmp_path / key_image_name(1)).unlink()
    cv2.imwrite(str(tmp_path / key_image_name(2)), np.zeros((10, 10), np.uint8))
    with pytest.warns(HbvsWarning) as recorded:
        route = read_route(tmp_path)
    caught = hbvs_warnings(recorded)
    assert [k.index for k in route.keys] == [0]
    assert len(caught) == 2 and "key 1 left out" in str(caught[0].message)
    assert "10x10, the route's camera 64x48" in route.skipped[1]
    (tmp_path / key_image_name(0)).write_bytes(b"not a png")
    with pytest.warns(HbvsWarning), pytest.raises(InputError, match="none of its key images"):
        read_route(tmp_path)
    assert len(read_route(tmp_path, images=False).keys) == 3  # unchecked, all kept


def test_a_route_without_its_calibration_is_refused(tmp_path):
    _route(tmp_path)
    (tmp_path / "camera.yaml").unlink()
    with pytest.raises(InputError, match=r"camera\.yaml"):
        read_route(tmp_path)


def test_points_routes_have_no_images_and_the_document_says_so(tmp_path):
    route = _route(tmp_path, images=False)
    doc = route_document(route)
    assert [k["image"] for k in doc["keys"]] == [None, None, None]
    assert doc["keys"][1]["H_from_previous"] == (np.eye(3) * 2).tolist()
    read = read_route(tmp_path)
    with pytest.raises(InputError, match="has no image"):
        read.image_of(read.keys[0])
