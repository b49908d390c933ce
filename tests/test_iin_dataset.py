"""The one episode-dataset reader: real IIN v3 files and ours, same schema, clear errors."""

from __future__ import annotations

import gzip
import json

import pytest

from steps.datasets import iin
from tests.conftest import FIXTURE_DATASET


def _key_shape(value):
    """The nested key order and JSON types of a document (list items: the first item's shape)."""
    if isinstance(value, dict):
        return {"keys": list(value.keys()), "values": [_key_shape(v) for v in value.values()]}
    if isinstance(value, list):
        return ["list", _key_shape(value[0])] if value else ["list"]
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, (int, float)):
        return "number"
    return type(value).__name__


def _load(path):
    with gzip.open(path, "rt") as f:
        return json.load(f)


def test_reads_the_real_val_mini_split():
    scenes = iin.read_split(FIXTURE_DATASET, "val_mini")
    assert sorted(scenes) == ["TEEsavR23oF", "wcojb4TFT35"]
    assert sum(len(s.episodes) for s in scenes.values()) == 48
    assert sum(len(s.goals) for s in scenes.values()) == 38
    episode = scenes["TEEsavR23oF"].episodes[0]
    assert episode.scene_name == "TEEsavR23oF"
    assert episode.goal.object_category == episode.object_category
    assert episode.image_goal.image_dimensions == [512, 512]
    assert len(episode.start_rotation) == 4


def test_real_files_round_trip_unchanged():
    for content in sorted((FIXTURE_DATASET / "val_mini" / "content").glob("*.json.gz")):
        original = _load(content)
        parsed = iin.read_scene_episodes(content)
        assert json.loads(json.dumps(parsed.to_json())) == original


def test_our_files_match_the_real_schema(tiny_world):
    real = _load(FIXTURE_DATASET / "val_mini" / "content" / "TEEsavR23oF.json.gz")
    ours = _load(tiny_world.episodes_root / tiny_world.split / "content" / f"{tiny_world.scene}.json.gz")
    assert list(ours) == list(real)
    real_goal, our_goal = next(iter(real["goals"].values())), next(iter(ours["goals"].values()))
    assert _key_shape(our_goal) == _key_shape(real_goal)
    assert _key_shape(ours["episodes"][0]) == _key_shape(real["episodes"][0])
    assert all(key.startswith(f"{tiny_world.scene}_") for key in ours["goals"])
    assert _load(tiny_world.episodes_root / tiny_world.split / f"{tiny_world.split}.json.gz") == {"episodes": []}
    scenes = iin.read_split(tiny_world.episodes_root, tiny_world.split)
    assert list(scenes) == [tiny_world.scene]
    assert len(scenes[tiny_world.scene].episodes) == tiny_world.config["world"]["splits"]["val"]["episodes_per_scene"]


def _write(path, payload):
    with gzip.open(path, "wt") as f:
        json.dump(payload, f)


def test_errors_name_the_file_and_key(tmp_path):
    real = _load(FIXTURE_DATASET / "val_mini" / "content" / "TEEsavR23oF.json.gz")
    bad = json.loads(json.dumps(real))
    del bad["episodes"][3]["goal_image_id"]
    path = tmp_path / "bad.json.gz"
    _write(path, bad)
    with pytest.raises(iin.DatasetFormatError, match=r"bad.json.gz: episodes\[3\] lacks key\(s\) \['goal_image_id'\]"):
        iin.read_scene_episodes(path)

    bad = json.loads(json.dumps(real))
    key = next(iter(bad["goals"]))
    bad["goals"][key]["view_points"][0]["agent_state"]["position"] = [1.0, 2.0]
    _write(path, bad)
    with pytest.raises(iin.DatasetFormatError, match=r"view_points\[0\].agent_state.position should be a list of 3"):
        iin.read_scene_episodes(path)

    bad = json.loads(json.dumps(real))
    bad["episodes"][0]["surprise"] = 1
    _write(path, bad)
    with pytest.raises(iin.DatasetFormatError, match="unknown key"):
        iin.read_scene_episodes(path)

    path.write_bytes(b"\x1f\x8b\x08\x00garbage")
    with pytest.raises(iin.DatasetFormatError, match="not a readable gzipped JSON"):
        iin.read_scene_episodes(path)

    with pytest.raises(FileNotFoundError, match="index"):
        iin.read_split(tmp_path, "nope")


def test_writes_are_deterministic(tmp_path):
    content = iin.read_scene_episodes(FIXTURE_DATASET / "val_mini" / "content" / "wcojb4TFT35.json.gz")
    a, b = tmp_path / "a.json.gz", tmp_path / "b.json.gz"
    iin.write_scene_episodes(a, content)
    iin.write_scene_episodes(b, content)
    assert a.read_bytes() == b.read_bytes()
    assert not list(tmp_path.glob("*.tmp"))
