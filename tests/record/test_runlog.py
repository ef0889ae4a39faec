"""The run log: fixed columns, values as written, empty cells for what is not known."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hbvs.control.base import Command, Status
from hbvs.core.errors import InputError
from hbvs.core.geometry import Pose, ScaledPose
from hbvs.core.measurement import Measurement
from hbvs.record.runlog import CORE_FIELDS, RunLog, load_log, read_log
from hbvs.runtime.step import Step

SPENT = {"sense": 0.0125, "features": 0.003, "unknown": 1.0}


def test_rows_hold_what_was_measured_and_commanded(tmp_path):
    H = np.arange(9, dtype=float).reshape(3, 3)
    m = Measurement(
        t=0.1,
        valid=True,
        H=H,
        e_cx=1.5,
        e_tx=-2.0,
        psi=math.radians(10),
        pose_scaled=ScaledPose(0.2, -0.8, 0.1),
    )
    with RunLog(tmp_path / "log.csv", ("case", "h13_ref")) as log:
        command = Command(0.01, -0.2, Status.RUNNING, "", {"case": 1, "h13_ref": 3.25})
        truth = Pose(0.1, -0.4, math.radians(20))
        log.step(Step(0, 0.1, m, command, (0.01, -0.2), (0.0, 0.0), truth=truth, timings=SPENT))
        lost = Measurement.invalid(0.2, "too few matches")
        hold = Command.stop(Status.HOLD, "too few matches")
        log.step(Step(1, 0.2, lost, hold, (0.0, 0.0), (0.0, 0.0)))
    rows = read_log(tmp_path / "log.csv")
    assert tuple(rows)[: len(CORE_FIELDS)] == CORE_FIELDS
    assert rows["H_13"][0] == "2" and rows["h13"][0] == "2" and rows["h33"][0] == "8"
    assert float(rows["phi_deg"][0]) == 20.0
    assert float(rows["psi_deg"][0]) == 10.0
    assert rows["case"] == ["1", ""]
    assert rows["valid"] == ["1", "0"]
    assert rows["x_m"][1] == "" and rows["h13"][1] == ""
    assert rows["status"] == ["running", "hold"]
    assert rows["message"][1] == "too few matches"
    assert (rows["v_cmd"][0], rows["w_cmd"][0], rows["v"][0], rows["w"][0]) == (
        "0.01",
        "-0.2",
        "0",
        "0",
    )
    assert rows["ms_sense"] == ["12.5", ""] and rows["ms_features"] == ["3", ""]
    assert "ms_unknown" not in rows  # only the known stages have columns


def _log_of(tmp_path, steps: int):
    """A real log of ``steps`` rows (and its text)."""
    path = tmp_path / "log.csv"
    with RunLog(path, ("case",)) as log:
        for k in range(steps):
            m = Measurement.invalid(0.1 * k, "none")
            command = Command(0.01 * k, 0.0, Status.RUNNING, "", {"case": 1})
            truth = Pose(0.1, -0.4, 0.2)
            log.step(Step(k, 0.1 * k, m, command, (0.01, 0.0), (0.01, 0.0), truth=truth))
    return path


def test_a_row_cut_short_is_left_out_and_named(tmp_path):
    path = _log_of(tmp_path, 5)
    data = path.read_bytes()
    path.write_bytes(data[: data.rstrip().rfind(b"\n") + 30])  # the last row cut after 30 bytes
    rows = load_log(path)
    assert rows.columns["step"] == ["0", "1", "2", "3"]
    assert len(rows.skipped) == 1
    line, why = rows.skipped[0]
    assert line == 6 and why.endswith(f"of {len(rows.columns)} fields")


def test_damaged_rows_say_why(tmp_path):
    path = _log_of(tmp_path, 4)
    lines = path.read_bytes().split(b"\r\n")
    lines[1] = lines[1].replace(b"0,", b"x,", 1)  # step is not a number
    lines[2] = b"\x00" * len(lines[2])  # a block of zeros, as a crash can leave
    lines[3] = lines[3].replace(b",running,", b",\xff\xfe,")  # bytes that are not text
    path.write_bytes(b"\r\n".join(lines))
    rows = load_log(path)
    assert rows.columns["step"] == ["3"]
    whys = dict(rows.skipped)
    assert sorted(whys) == [2, 3, 4]
    assert "step" in whys[2] and "fields" in whys[3] and "not text" in whys[4]
    assert read_log(path) == rows.columns


@pytest.mark.parametrize(("data", "match"), [(b"", "header"), (b"hello\n", "header")])
def test_a_file_that_is_no_log_is_an_input_error(tmp_path, data, match):
    path = tmp_path / "log.csv"
    path.write_bytes(data)
    with pytest.raises(InputError, match=match):
        load_log(path)


def test_a_last_row_without_its_end_of_line_is_left_out(tmp_path):
    path = _log_of(tmp_path, 3)
    path.write_bytes(path.read_bytes()[:-3])  # every field there, the last one cut: '1\r\n' -> ''
    rows = load_log(path)
    assert rows.columns["step"] == ["0", "1"]
    assert rows.skipped == [(4, "cut short (no end of line)")]


def test_a_long_log_is_thinned_evenly_keeping_its_last_row_and_every_damaged_one(tmp_path):
    path = _log_of(tmp_path, 1000)
    lines = path.read_bytes().split(b"\r\n")
    lines[501] = lines[501].replace(b"500,", b"x,", 1)  # step 500 damaged
    path.write_bytes(b"\r\n".join(lines))
    rows = load_log(path, max_rows=100)
    steps = [int(s) for s in rows.columns["step"]]
    assert len(steps) <= 102 and steps[0] == 0 and steps[-1] == 999
    assert steps[:3] == [0, 11, 22]  # 1001 lines: every 11th of the 999 valid rows
    assert rows.skipped == [(502, "step is 'x', not a number")]
    assert len(load_log(path).columns["step"]) == 999  # unthinned by default
