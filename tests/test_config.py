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


def test_variants_may_not_change_the_world():
    bad = cfg.merge(cfg.load(), {"variants": {"bigger": {"world": {"scene": {"rooms": [5, 6]}}}}})
    with pytest.raises(cfg.ConfigError, match="variants.bigger"):
        cfg.validate(bad)


def test_variant_overrides_are_validated():
    bad = cfg.merge(cfg.load(), {"variants": {"wide": {"agent": {"radius": "big"}}}})
    with pytest.raises(cfg.ConfigError, match="variant 'wide', key 'agent.radius'"):
        cfg.validate(bad)


def test_stage_variant_reuses_unchanged_upstream():
    base = cfg.load()
    same = cfg.validate(cfg.merge(base, {"variants": {"same": {"agent": copy.deepcopy(base["agent"])}}}))
    assert cfg.stage_variant(same, "same", "world") == cfg.BASE_VARIANT
    changed = cfg.validate(cfg.merge(base, {"variants": {"wide": {"agent": {"radius": 0.25}}}}))
    assert cfg.stage_variant(changed, "wide", "world") == "wide"
    assert cfg.variant_config(changed, "wide")["agent"]["radius"] == 0.25
    with pytest.raises(cfg.ConfigError, match="unknown variant"):
        cfg.variant_config(changed, "nope")


def test_stage_config_json_round_trips():
    base = cfg.load()
    text = cfg.stage_config_json(base, cfg.BASE_VARIANT, "world")
    parsed = cfg.parse_config_json(text)
    for section in cfg.stage_sections("world"):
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
