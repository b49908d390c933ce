"""Config validation, defaults, variants and derived names."""

from __future__ import annotations


import pytest
import yaml

from steps import config as cfg
from steps import stages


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
    monkeypatch.setitem(stages.STAGES, "match", stages.Stage("match", ("match",), ("mapping",)))
    base = cfg.load()
    base["match"] = {"matcher": "lightglue"}
    base["variants"] = {"sift": {"match": {"matcher": "sift"}}, "same": {"match": {"matcher": "lightglue"}},
                        "fast": {"mapping": {"iterations": 5}}}
    assert stages.stage_variant(base, "sift", "world_scene") == cfg.BASE_VARIANT  # upstream artifacts reused
    assert stages.stage_variant(base, "sift", "explore") == cfg.BASE_VARIANT
    assert stages.stage_variant(base, "sift", "mapping") == cfg.BASE_VARIANT
    assert stages.stage_variant(base, "sift", "match") == "sift"
    assert stages.stage_variant(base, "same", "match") == cfg.BASE_VARIANT  # no actual change
    assert stages.stage_variant(base, "fast", "mapping") == "fast"
    assert stages.stage_variant(base, "fast", "match") == "fast"  # an upstream stage changed
    assert cfg.variant_config(base, "sift")["match"]["matcher"] == "sift"
    assert "sift" not in stages.job_config_json(base, "explore", "sift")
    with pytest.raises(cfg.ConfigError, match="unknown variant"):
        cfg.variant_config(base, "nope")


def test_jobs_receive_only_the_keys_they_read():
    base = cfg.load()
    scene_job = stages.job_config(base, "world_scene")
    assert set(scene_job) == {"seed", "agent", "world"}
    assert set(scene_job["world"]) == {"scene_dataset", "scene", "navgrid"}  # no splits, no episode settings
    assert set(stages.job_config(base, "mapping")) == {"seed", "mapping"}
    assert set(stages.job_config(base, "explore")) == {"agent", "simulator", "explore"}
    assert stages.upstream_closure("mapping") == ("world_scene", "world_episodes", "explore", "mapping")
    shared = {name for name, s in stages.STAGES.items() if s.shared}
    forbidden = set(yaml.safe_load(cfg.SCHEMA_PATH.read_text())["properties"]["variants"]["additionalProperties"]
                    ["propertyNames"]["not"]["enum"])
    for name in shared:  # variants may not change what shared stages read
        assert {path.split(".")[0] for path in stages.STAGES[name].reads} <= forbidden, name


def test_job_config_json_round_trips():
    base = cfg.load()
    text = stages.job_config_json(base, "explore")
    parsed = cfg.parse_config_json(text)
    assert parsed == stages.job_config(base, "explore")
    assert "mapping" not in parsed  # nothing is filled in
    with pytest.raises(cfg.ConfigError, match="not valid JSON"):
        cfg.parse_config_json("{nope")
    with pytest.raises(cfg.ConfigError, match="explore.max_steps"):
        cfg.parse_config_json('{"explore": {"max_steps": "many"}}')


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
