"""Configuration: defaults, TOML files, overrides, one-line errors."""

from __future__ import annotations

import tomllib

import pytest

from hbvs.config import dump_config, resolve_config
from hbvs.core.errors import ConfigError


def test_defaults_are_the_reports_setup():
    c = resolve_config()
    assert (c.start.x_m, c.start.z_m, c.start.phi_deg) == (0.12, -0.40, 20.0)
    assert c.scene.wall_distance_m == 0.5
    assert (c.camera.width, c.camera.height, c.camera.hfov_deg) == (640, 480, 60.0)
    assert (c.controller.seed.k13, c.controller.seed.k33) == (4.0, 2.0)
    assert c.camera.camera().alpha_x == pytest.approx(320 / 0.5773502691896257)


def test_file_then_overrides(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text("[loop]\nrate_hz = 20\ndelay_samples = 0\n[controller.seed]\nk13 = 3\n")
    c = resolve_config(f, {"loop": {"rate_hz": 5}})
    assert c.loop.rate_hz == 5 and c.loop.delay_samples == 0 and c.controller.seed.k13 == 3


def test_a_mistake_in_the_file_is_named_though_a_flag_replaces_the_value(tmp_path, capsys):
    """``fidelity = "quantum"`` in the file and ``--fidelity model`` on the command line: the
    file would fail without the flag, so it is refused now (exit 1, the file named)."""
    from hbvs.cli import main

    f = tmp_path / "c.toml"
    f.write_text('fidelity = "quantum"\n')
    with pytest.raises(ConfigError, match=r"fidelity: .*'quantum'.* in .*c\.toml"):
        resolve_config(f, {"fidelity": "model"})
    out = tmp_path / "run"
    argv = ["simulate", "--config", str(f), "--fidelity", "model", "--out", str(out)]
    assert main(argv) == 1
    assert "c.toml" in capsys.readouterr().err and not out.exists()


def test_dump_round_trips(tmp_path):
    c = resolve_config(overrides={"start": {"x_m": -0.1, "z_m": -0.6, "phi_deg": -12}})
    f = tmp_path / "c.toml"
    f.write_text(dump_config(c))
    assert resolve_config(f) == c
    assert tomllib.loads(dump_config(c))["start"]["x_m"] == -0.1


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[loop]\nrate_hz = -1\n", r"loop\.rate_hz: Input should be greater than 0 \(got -1\)"),
        ("[loop]\nrat_hz = 2\n", r"loop\.rat_hz: Extra inputs are not permitted"),
        ("[controller]\nname = 'pid'\n", r"controller\.name"),
        ("[controller.seed]\nt1_s = 50\n", r"t1_s \(50.0\) must be smaller than t2_s"),
        ("[start]\nx_m = 'near'\n", r"start\.x_m"),
        ("[loop\n", r"not valid TOML"),
        # keys that did nothing, removed: an old file that sets them is told so
        ("[controller.fov_homing]\nback_m = 0.12\n", r"fov_homing\.back_m: Extra inputs"),
        ("[controller.fov_homing.endgame]\ncreep_time_s = 3\n", r"endgame\.creep_time_s: Extra"),
    ],
)
def test_invalid_files_give_one_line_errors(tmp_path, text, match):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ConfigError, match=match) as info:
        resolve_config(f)
    assert "\n" not in str(info.value)


def test_missing_and_binary_files(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        resolve_config(tmp_path / "nope.toml")
    f = tmp_path / "bin.toml"
    f.write_bytes(b"\xff\xfe\x00\x01")
    with pytest.raises(ConfigError, match="not"):
        resolve_config(f)


def test_configuration_doc_is_current():
    from hbvs.config.reference import config_reference

    from ..support import ROOT

    doc = (ROOT / "docs" / "configuration.md").read_text(encoding="utf-8")
    assert doc == config_reference(), "regenerate docs/configuration.md from config_reference()"


def _numeric_keys(model, prefix=""):
    from pydantic import BaseModel

    for name, info in model.model_fields.items():
        ann = info.annotation
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            yield from _numeric_keys(ann, f"{prefix}{name}.")
        elif ann in (int, float, int | None, float | None):
            yield f"{prefix}{name}", info


def test_every_number_of_the_configuration_has_both_bounds():
    from hbvs.config import SimConfig

    keys = dict(_numeric_keys(SimConfig))
    assert len(keys) > 100
    for key, info in keys.items():
        kinds = {
            k
            for meta in info.metadata
            for k in ("gt", "ge", "lt", "le")
            if getattr(meta, k, None) is not None
        }
        assert kinds & {"gt", "ge"} and kinds & {"lt", "le"}, (
            f"{key} needs a lower and an upper bound"
        )


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_non_finite_numbers_in_a_file_name_the_key(tmp_path, value):
    f = tmp_path / "c.toml"
    f.write_text(f"[controller.fov_homing]\nk_v = {value}\n")
    with pytest.raises(ConfigError, match=r"controller\.fov_homing\.k_v: Input should be a finite"):
        resolve_config(f)
