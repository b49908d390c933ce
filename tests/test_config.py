"""Config validation, defaults, variants and derived names."""

from __future__ import annotations

import copy

import pytest

from steps import config as cfg


def test_default_config_validates_and_fills_defaults():
    loaded = cfg.load()
    assert loaded["world"]["navgrid"]["cell"] == 0.05
    minimal = cfg.validate({})
    assert minimal["world"]["episodes"]["image_size"] == 512
    assert minimal["agent"]["radius"] == 0.17
    assert minimal["world"]["splits"]["val"]["scenes"] >= 3


@pytest.mark.parametrize(
    "patch, key",
    [
        ({"world": {"scene": {"wall_heigth": 2.6}}}, "world.scene"),
        ({"world": {"navgrid": {"cell": "fine"}}}, "world.navgrid.cell"),
        ({"world": {"navgrid": {"cell": 0.2}}}, "world.navgrid.cell"),
        ({"agent": {"radius": -1}}, "agent.radius"),
        ({"bogus": 1}, "(top level)"),
        ({"world": {"splits": {"val": {"scenes": 0, "episodes_per_scene": 3}}}}, "world.splits.val.scenes"),
    ],
)
def test_bad_config_names_the_key(patch, key):
    with pytest.raises(cfg.ConfigError) as error:
        cfg.validate(cfg.merge(cfg.load(), patch))
    assert f"key '{key}'" in str(error.value)


@pytest.mark.parametrize("section", ["world", "seed", "agent", "simulator", "explore"])
def test_variants_may_not_change_shared_stages(section):
    bad = cfg.merge(cfg.load(), {"variants": {"bigger": {section: {}}}})
    with pytest.raises(cfg.ConfigError, match="variants.bigger"):
        cfg.validate(bad)


def test_variant_overrides_are_validated():
    bad = cfg.merge(cfg.load(), {"variants": {"wide": {"navigaton": {"classifier": "random"}}}})
    with pytest.raises(cfg.ConfigError, match="variant 'wide', key '\\(top level\\)'.*navigaton"):
        cfg.validate(bad)


def test_stage_variant_reuses_unchanged_upstream(monkeypatch):
    # A downstream stage reading its own section, as the later stages will.
    monkeypatch.setattr(cfg, "STAGE_SECTIONS", {**cfg.STAGE_SECTIONS, "match": ("match",)})
    monkeypatch.setattr(cfg, "STAGE_ORDER", tuple(cfg.STAGE_SECTIONS))
    base = cfg.load()
    base["match"] = {"matcher": "lightglue"}
    base["variants"] = {"sift": {"match": {"matcher": "sift"}}, "same": {"match": {"matcher": "lightglue"}}}
    assert cfg.stage_variant(base, "sift", "world") == cfg.BASE_VARIANT  # upstream artifacts reused
    assert cfg.stage_variant(base, "sift", "explore") == cfg.BASE_VARIANT
    assert cfg.stage_variant(base, "sift", "match") == "sift"
    assert cfg.stage_variant(base, "same", "match") == cfg.BASE_VARIANT  # no actual change
    assert cfg.variant_config(base, "sift")["match"]["matcher"] == "sift"
    assert "sift" not in cfg.stage_config_json(base, "sift", "explore")
    with pytest.raises(cfg.ConfigError, match="unknown variant"):
        cfg.variant_config(base, "nope")


def test_stage_config_json_round_trips():
    base = cfg.load()
    text = cfg.stage_config_json(base, cfg.BASE_VARIANT, "explore")
    parsed = cfg.parse_config_json(text)
    for section in cfg.stage_sections("explore"):
        assert parsed[section] == base[section]
    with pytest.raises(cfg.ConfigError, match="not valid JSON"):
        cfg.parse_config_json("{nope")


def test_scene_names_are_hm3d_like_and_deterministic():
    base = cfg.load()
    names = cfg.scene_names(base, "val")
    assert len(names) == base["world"]["splits"]["val"]["scenes"]
    assert all(len(n) == 11 and n.isalnum() for n in names)
    assert names == cfg.scene_names(cfg.load(), "val")
    assert len(set(names) | set(cfg.scene_names(base, "train"))) == len(names) + base["world"]["splits"]["train"]["scenes"]
    other = cfg.merge(base, {"seed": 1})
    assert cfg.scene_names(other, "val") != names
    with pytest.raises(cfg.ConfigError, match="unknown split"):
        cfg.scene_names(base, "test")
