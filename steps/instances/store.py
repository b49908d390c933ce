"""``instances.h5``: the instance table, members and ranked views of one scene and map variant.

Layout (docs/instances.md):

    /instances/id              int32   [I]      0..I-1
    /instances/category        str     [I]      goal category name
    /instances/label           int32   [I]      class index in the checkpoint's ``classes``
    /instances/centroid        float64 [I, 3]   mean member centre, world (habitat, +y up), metres
    /instances/box_min         float64 [I, 3]   axis-aligned box of the member centres, metres
    /instances/box_max         float64 [I, 3]
    /instances/gaussian_count  int64   [I]
    /instances/member_offset   int64   [I+1]    members of instance i: /members/index[off[i]:off[i+1]]
    /instances/view_offset     int64   [I+1]    views of instance i: /views/*[off[i]:off[i+1]], best first
    /members/index             int64   [sum M]  indices into the checkpoint's Gaussians, ascending per instance
    /views/instance            int32   [V]
    /views/rank                int32   [V]      0 = best
    /views/frame               int64   [V]      observation-store frame index
    /views/score, coverage, whole, visible, centrality, distance (metres), distance_factor  float64 [V]
    /views/pixels              int64   [V]      sensor pixels of the instance in the frame
    attributes: format, format_version, scene, split, checkpoint, observations, classes (JSON),
                gaussian_count, instance_count, coordinate_frame, params (JSON), config (JSON),
                cluster_stats (JSON), candidate_frames (JSON)

Written through :func:`steps.atomic.atomic_path`; :func:`read_instances` names the file in every error.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from ..atomic import atomic_path
from .cluster import Instance
from .views import VIEW_FIELDS, ViewScore

FORMAT = "gaussnav-instances"
FORMAT_VERSION = 1
COORDINATE_FRAME = "habitat world: metres, +y up (the checkpoint's means)"
_FLOAT_VIEW_FIELDS = tuple(f for f in VIEW_FIELDS if f not in ("frame", "pixels"))


class InstancesFileError(ValueError):
    """An instances file that is missing, of another format or inconsistent; names the file."""


@dataclass
class InstanceSet:
    instances: list[Instance]
    views: list[list[ViewScore]]  # per instance, best first
    attrs: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.instances)


def write_instances(path: Path | str, instances: list[Instance], views: list[list[ViewScore]], attrs: dict) -> None:
    if len(views) != len(instances):
        raise ValueError("write_instances: one list of views per instance")
    n = len(instances)
    member_offset = np.zeros(n + 1, np.int64)
    member_offset[1:] = np.cumsum([inst.gaussian_count for inst in instances])
    view_offset = np.zeros(n + 1, np.int64)
    view_offset[1:] = np.cumsum([len(v) for v in views])
    flat = [(i, r, s) for i, vs in enumerate(views) for r, s in enumerate(vs)]
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["format"] = FORMAT
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["coordinate_frame"] = COORDINATE_FRAME
        f.attrs["instance_count"] = n
        for key, value in attrs.items():
            f.attrs[key] = json.dumps(value) if isinstance(value, (dict, list, tuple)) else value
        g = f.create_group("instances")
        g.create_dataset("id", data=np.array([inst.id for inst in instances], np.int32))
        g.create_dataset("category", data=np.array([inst.category for inst in instances], dtype=object),
                         dtype=h5py.string_dtype())
        g.create_dataset("label", data=np.array([inst.label for inst in instances], np.int32))
        for name in ("centroid", "box_min", "box_max"):
            g.create_dataset(name, data=np.array([getattr(inst, name) for inst in instances], np.float64).reshape(n, 3))
        g.create_dataset("gaussian_count", data=np.array([inst.gaussian_count for inst in instances], np.int64))
        g.create_dataset("member_offset", data=member_offset)
        g.create_dataset("view_offset", data=view_offset)
        members = np.concatenate([inst.members for inst in instances]) if n else np.zeros(0, np.int64)
        f.create_group("members").create_dataset("index", data=members.astype(np.int64), compression="gzip",
                                                 shuffle=True)
        v = f.create_group("views")
        v.create_dataset("instance", data=np.array([i for i, _, _ in flat], np.int32))
        v.create_dataset("rank", data=np.array([r for _, r, _ in flat], np.int32))
        v.create_dataset("frame", data=np.array([s.frame for _, _, s in flat], np.int64))
        v.create_dataset("pixels", data=np.array([s.pixels for _, _, s in flat], np.int64))
        for name in _FLOAT_VIEW_FIELDS:
            v.create_dataset(name, data=np.array([getattr(s, name) for _, _, s in flat], np.float64))


REQUIRED = ("instances/id", "instances/category", "instances/label", "instances/centroid", "instances/box_min",
            "instances/box_max", "instances/gaussian_count", "instances/member_offset", "instances/view_offset",
            "members/index", "views/instance", "views/rank", "views/frame", "views/pixels",
            *(f"views/{name}" for name in _FLOAT_VIEW_FIELDS))


def read_instances(path: Path | str) -> InstanceSet:
    path = Path(path)
    if not path.is_file():
        raise InstancesFileError(f"{path}: instances file does not exist")
    try:
        f = h5py.File(path, "r")
    except OSError as error:
        raise InstancesFileError(f"{path}: not a readable HDF5 file: {error}") from error
    with f:
        if f.attrs.get("format") != FORMAT:
            raise InstancesFileError(f"{path}: attribute 'format' is {f.attrs.get('format')!r}, expected {FORMAT!r}")
        if int(f.attrs.get("format_version", -1)) != FORMAT_VERSION:
            raise InstancesFileError(f"{path}: format_version {f.attrs.get('format_version')} "
                                     f"(this code reads {FORMAT_VERSION})")
        missing = [k for k in REQUIRED if k not in f]
        if missing:
            raise InstancesFileError(f"{path}: datasets {missing} are missing")
        d = {k: f[k][...] for k in REQUIRED}
        attrs = {}
        for key, value in f.attrs.items():
            if isinstance(value, str) and value[:1] in "{[":
                value = json.loads(value)
            attrs[key] = value.item() if isinstance(value, np.generic) else value
    n = d["instances/id"].shape[0]
    moff, voff = d["instances/member_offset"], d["instances/view_offset"]
    if moff.shape[0] != n + 1 or voff.shape[0] != n + 1 or moff[-1] != d["members/index"].shape[0] \
            or voff[-1] != d["views/frame"].shape[0]:
        raise InstancesFileError(f"{path}: instance offsets disagree with the member / view datasets")
    categories = [c.decode() if isinstance(c, bytes) else str(c) for c in d["instances/category"]]
    instances = [Instance(int(d["instances/id"][i]), categories[i], int(d["instances/label"][i]),
                          d["members/index"][moff[i]:moff[i + 1]].astype(np.int64), d["instances/centroid"][i],
                          d["instances/box_min"][i], d["instances/box_max"][i]) for i in range(n)]
    views = []
    for i in range(n):
        rows = range(voff[i], voff[i + 1])
        views.append([ViewScore(frame=int(d["views/frame"][r]), pixels=int(d["views/pixels"][r]),
                                **{name: float(d[f"views/{name}"][r]) for name in _FLOAT_VIEW_FIELDS})
                      for r in rows])
    return InstanceSet(instances, views, attrs)
