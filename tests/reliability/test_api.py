"""The library API is as safe as the CLI: HomingController.update refuses what cannot be an image
or a time with one typed error, converts the dtypes it documents, and only ever returns finite
commands within the wheel limits of the configuration's [robot] table."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hbvs import HomingController
from hbvs.control.base import Command, Status
from hbvs.core.errors import HbvsError, InputError
from hbvs.core.geometry import Pose, ScaledPose
from hbvs.core.measurement import Measurement
from hbvs.robot.diffdrive import DiffDrive

from ..scenes import CAMERA, image

TARGET = Pose(0.0, 0.0, 0.0)
START = Pose.from_degrees(0.12, -0.40, 20)
EPUCK = DiffDrive.epuck1()


def _controller(config=None, **kw) -> HomingController:
    return HomingController(image("wall", TARGET), CAMERA, config, **kw)


def _within_limits(cmd: Command, robot: DiffDrive = EPUCK) -> bool:
    left, right = robot.wheel_speeds(cmd.v, cmd.w)
    return max(abs(left), abs(right)) <= robot.max_wheel_speed * (1 + 1e-12)


class _Stub:
    """A stand-in estimator (hypothesis drives the measurements) or controller (the commands)."""

    def __init__(self, command: Command | None = None):
        self.next: Measurement | Command | None = command

    def measure(self, image, t):
        return self.next if isinstance(self.next, Measurement) else Measurement(t=t, valid=True)

    def update(self, m):
        return self.next

    def reset(self):
        pass


@pytest.fixture(scope="module")
def stubbed():
    """Controllers whose estimator is a stub: update costs no vision, the safety layer is real
    (and ``any command`` has a stub controller too)."""
    out = {}
    for name in ("fov_homing", "seed"):
        ctl = _controller({"controller": {"name": name}})
        ctl.estimator = _Stub()
        out[name] = ctl
    raw = _controller()
    raw.estimator, raw.controller = _Stub(), _Stub(Command(0.01, 0.1))
    out["any command"] = raw
    return out


@pytest.fixture
def ctl(stubbed):
    """A HomingController whose checks are real and whose vision and law are stubs."""
    c = stubbed["any command"]
    c.reset()
    c.controller.next = Command(0.01, 0.1)
    return c


@pytest.fixture(scope="module")
def view():
    return image("wall", START)


# --- images -------------------------------------------------------------------------------

_H, _W = CAMERA.height, CAMERA.width
BAD_IMAGES = {
    "None": (None, "is None"),
    "a list": ([[0, 1], [2, 3]], "numpy array, got list"),
    "a string": ("frame.png", "numpy array, got str"),
    "a number": (7, "numpy array, got int"),
    "one dimension": (np.zeros(_W, np.uint8), "has shape"),
    "two channels": (np.zeros((_H, _W, 2), np.uint8), "has shape"),
    "five channels": (np.zeros((_H, _W, 5), np.uint8), "has shape"),
    "four dimensions": (np.zeros((1, _H, _W, 3), np.uint8), "has shape"),
    "empty": (np.zeros((0, _W), np.uint8), "is empty"),
    "half the size": (np.zeros((_H // 2, _W // 2), np.uint8), "calibration is for 640x480"),
    "transposed": (np.zeros((_W, _H), np.uint8), "is 480x640 but the calibration"),
    "int8": (np.zeros((_H, _W), np.int8), "dtype int8"),
    "int16": (np.zeros((_H, _W), np.int16), "dtype int16"),
    "int32": (np.zeros((_H, _W), np.int32), "dtype int32"),
    "int64": (np.zeros((_H, _W), np.int64), "dtype int64"),
    "uint32": (np.zeros((_H, _W), np.uint32), "dtype uint32"),
    "uint64": (np.zeros((_H, _W), np.uint64), "dtype uint64"),
    "bool": (np.zeros((_H, _W), bool), "dtype bool"),
    "float16": (np.zeros((_H, _W), np.float16), "dtype float16"),
    "complex": (np.zeros((_H, _W), np.complex64), "dtype complex64"),
    "object": (np.full((_H, _W), None, object), "dtype object"),
    "NaN pixels": (np.full((_H, _W), np.nan, np.float32), "NaN or infinite"),
    "an infinite pixel": (np.where(np.eye(_H, _W) > 0, np.inf, 0.5), "NaN or infinite"),
}


@pytest.mark.parametrize("case", BAD_IMAGES, ids=list(BAD_IMAGES))
def test_an_image_that_cannot_be_one_is_an_input_error(ctl, view, case):
    bad, words = BAD_IMAGES[case]
    assert ctl.update(view, 0.0).status is Status.RUNNING
    with pytest.raises(InputError, match=words) as err:
        ctl.update(bad, 0.2)
    assert isinstance(err.value, HbvsError) and "\n" not in str(err.value)
    # refused whole: its time was not taken (0.1 s is not "backwards"), the controller goes on
    assert ctl.update(view, 0.1).status is Status.RUNNING


@pytest.mark.slow
@pytest.mark.parametrize(
    "convert",
    [
        lambda g: g.astype(np.uint16) * 257,
        lambda g: g.astype(np.float32) / 255.0,
        lambda g: g.astype(np.float64) / 255.0,
        lambda g: g[:, :, None],
        lambda g: np.dstack([g, g, g]),
        lambda g: np.dstack([g, g, g, np.full_like(g, 255)]),
    ],
    ids=["uint16", "float32", "float64", "H x W x 1", "BGR", "BGRA"],
)
def test_documented_dtypes_and_shapes_measure_like_8_bit_grey(view, convert):
    """16-bit and float images are converted as documented, not called textureless."""
    grey = view if view.ndim == 2 else view[:, :, 0]
    ref = _controller()
    ref.update(grey, 0.0)
    ctl = _controller()
    cmd = ctl.update(convert(grey), 0.0)
    assert cmd.status is Status.RUNNING, cmd.message
    assert ctl.measurement.valid
    assert np.allclose(ctl.measurement.H, ref.measurement.H, atol=1e-2)


# --- times --------------------------------------------------------------------------------

BAD_TIMES = {
    "NaN": (0.0, math.nan, "finite"),
    "+inf": (0.0, math.inf, "finite"),
    "-inf": (0.0, -math.inf, "finite"),
    "None": (0.0, None, "number of seconds"),
    "a word": (0.0, "soon", "number of seconds"),
    "complex": (0.0, 1j, "number of seconds"),
    "backwards": (1.0, 0.5, "went backwards"),
    "a hair backwards": (1.0, 1.0 - 1e-9, "went backwards"),
    "backwards below zero": (0.0, -3.0, "went backwards"),
    "a huge jump": (0.0, 1e6, "jumped"),
    "just over the gap": (0.0, 2.0 + 1e-6, "jumped"),
    "a jump to the far future": (0.0, 1e300, "jumped"),
}


@pytest.mark.parametrize("case", BAD_TIMES, ids=list(BAD_TIMES))
def test_a_time_that_cannot_be_the_next_one_is_an_input_error(ctl, view, case):
    first, bad, words = BAD_TIMES[case]
    ctl.update(view, first)
    with pytest.raises(InputError, match=words):
        ctl.update(view, bad)


def test_equal_times_pass_and_reset_allows_a_new_clock(ctl, view):
    ctl.update(view, 5.0)
    assert ctl.update(view, 5.0).status is Status.RUNNING
    ctl.reset()
    assert ctl.update(view, 0.0).status is Status.RUNNING


@pytest.mark.slow
def test_the_largest_gap_is_a_setting(view):
    ctl = _controller(max_gap_s=0.5)
    ctl.update(view, 0.0)
    ctl.update(view, 0.5)  # at the limit: fine
    with pytest.raises(InputError, match=r"max_gap_s = 0\.5 s"):
        ctl.update(view, 1.01)
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(HbvsError, match="max_gap_s"):
            _controller(max_gap_s=bad)


# --- commands -----------------------------------------------------------------------------


@pytest.mark.slow
def test_commands_are_limited_to_the_configured_wheels(view):
    """A fast controller setting: the law's commands are scaled to the configured wheels (the
    controller predicts its motion from them), and so is update's; the e-puck2's are faster."""
    fast = {
        "controller": {
            "fov_homing": {"v_max_m_s": 2.0, "w_max_rad_s": 20.0, "k_phi": 50.0},
            "search": {"confirm_frames": 1},  # home on the first frame: no standing still
        }
    }
    ctl = _controller(fast)
    cmd = ctl.update(view, 0.0)
    raw = ctl.raw_command
    assert _within_limits(raw) and cmd.status is Status.RUNNING and _within_limits(cmd)
    robot = DiffDrive()
    assert max(abs(s) for s in robot.wheel_speeds(cmd.v, cmd.w)) == pytest.approx(
        robot.max_wheel_speed
    )  # at the limit, not below it
    e2 = _controller({**fast, "robot": {"max_steps_per_s": 1100.0}})
    assert abs(e2.update(view, 0.0).w) > abs(cmd.w)  # the e-puck2's wheels are faster


_floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
_moderate = st.floats(-5.0, 5.0, allow_nan=False)


@st.composite
def measurements(draw, t: float) -> Measurement:
    """A measurement as a front end could hand it over, from plausible to absurd."""
    pick = draw(st.sampled_from(["plausible", "absurd", "invalid"]))
    if pick == "invalid":
        return Measurement.invalid(t, "too few matches")
    num = _moderate if pick == "plausible" else _floats
    H = np.array([[draw(num) for _ in range(3)] for _ in range(3)])
    if pick == "plausible":
        H = np.eye(3) + 0.1 * H
        H[0, 2] *= 1000.0
    pose = ScaledPose(draw(num), draw(num), draw(num))
    return Measurement(
        t=t,
        valid=True,
        H=H,
        e_cx=draw(num) * 100,
        e_tx=draw(num) * 100,
        psi=draw(num),
        pose_scaled=pose,
    )


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # absurd measurements overflow numpy
@settings(
    max_examples=150,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(data=st.data(), name=st.sampled_from(["fov_homing", "seed"]))
def test_every_command_of_a_real_controller_is_finite_and_within_the_wheels(
    stubbed, view, data, name
):
    """Whatever the front end measures, at whatever times: the real controllers' commands reach
    the user finite, within the wheels, and zero unless running."""
    ctl = stubbed[name]
    ctl.reset()
    t = data.draw(st.floats(-1e3, 1e3))
    for _ in range(data.draw(st.integers(1, 12))):
        ctl.estimator.next = data.draw(measurements(t))
        cmd = ctl.update(view, t)
        assert math.isfinite(cmd.v) and math.isfinite(cmd.w)
        assert _within_limits(cmd, ctl.robot)
        assert cmd.status is Status.RUNNING or (cmd.v, cmd.w) == (0.0, 0.0)
        t += data.draw(st.floats(0.0, ctl.max_gap_s))


@settings(
    max_examples=300,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(v=_floats, w=_floats, status=st.sampled_from(list(Status)))
def test_any_controller_output_reaches_the_user_finite_and_limited(stubbed, view, v, w, status):
    ctl = stubbed["any command"]
    ctl.reset()
    ctl.controller.next = Command(v, w, status, "")
    cmd = ctl.update(view, 0.0)
    assert math.isfinite(cmd.v) and math.isfinite(cmd.w)
    assert _within_limits(cmd)
    finite = math.isfinite(v) and math.isfinite(w)
    if status is not Status.RUNNING:
        assert (cmd.v, cmd.w, cmd.status) == (0.0, 0.0, status)
    elif not finite:
        assert (cmd.v, cmd.w, cmd.status) == (0.0, 0.0, Status.FAILED)
        assert "not a finite number" in cmd.message
    else:
        assert cmd.status is Status.RUNNING
        if _within_limits(Command(v, w)):
            assert (cmd.v, cmd.w) == (v, w)  # unchanged when the wheels can do it
        else:
            s = max(abs(v), abs(w))  # the same direction in (v, w): the same curvature
            assert abs(cmd.v * (w / s) - cmd.w * (v / s)) <= 1e-9 * max(abs(cmd.v), abs(cmd.w))
            assert cmd.v * v >= 0 and cmd.w * w >= 0
