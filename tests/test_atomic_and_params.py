"""The shared plumbing: atomic writes and the typed-parameter builder."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from steps.atomic import atomic_path, write_json
from steps.params import ParamsError, build


def test_atomic_path_renames_on_success_and_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "sub" / "table.csv"
    with atomic_path(target) as tmp:
        assert tmp.parent == target.parent and tmp.suffix == ".csv" and tmp != target
        tmp.write_text("a,b\n")
    assert target.read_text() == "a,b\n"
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("killed mid-write")
    assert target.read_text() == "a,b\n"  # the old file is untouched
    assert sorted(p.name for p in target.parent.iterdir()) == ["table.csv"]  # no temporary left
    with pytest.raises(FileNotFoundError, match="produced no file"):
        with atomic_path(tmp_path / "never.json"):
            pass
    assert not (tmp_path / "never.json").exists()
    write_json(tmp_path / "x.json", {"k": 1})
    assert (tmp_path / "x.json").read_text() == '{\n "k": 1\n}'


@dataclass(frozen=True)
class Inner:
    size: tuple[float, float]
    count: int


@dataclass(frozen=True)
class Outer:
    rate: float
    inner: Inner
    names: tuple[str, ...]
    constant: int = 3  # not configured


def test_build_converts_by_annotation_and_names_bad_keys():
    p = build(Outer, {"rate": 1, "inner": {"size": [1, 2.5], "count": 4}, "names": ["a", "b"]}, "sec")
    assert p == Outer(1.0, Inner((1.0, 2.5), 4), ("a", "b"))
    assert isinstance(p.rate, float) and isinstance(p.inner.size, tuple) and isinstance(p.inner.size[0], float)
    with pytest.raises(ParamsError, match="'sec.inner.bogus'"):
        build(Outer, {"rate": 1, "inner": {"size": [1, 2], "count": 4, "bogus": 0}, "names": []}, "sec")
    with pytest.raises(ParamsError, match="'sec.rate' is missing"):
        build(Outer, {"inner": {"size": [1, 2], "count": 4}, "names": []}, "sec")
    with pytest.raises(ParamsError, match="'sec.inner.size' must have 2 items"):
        build(Outer, {"rate": 1, "inner": {"size": [1], "count": 4}, "names": []}, "sec")
    with pytest.raises(ParamsError, match="'sec.inner' must be a mapping"):
        build(Outer, {"rate": 1, "inner": 5, "names": []}, "sec")
