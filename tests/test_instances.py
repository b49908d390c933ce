"""The instance stage: DBSCAN instances from Semantic Gaussians and their ranked training views.

Synthetic point sets and camera rigs (analytic depth of boxes) test the pieces exactly; the tiny
world's real map (built by the workflow) tests the stage end to end against the semantic sensor.
"""

from __future__ import annotations

import json
import math

import h5py
import numpy as np
import pytest

from steps.geometry import intrinsics, look_at_rotation
from steps.instances import (
    DepthFrame,
    InstanceParams,
    InstancesFileError,
    SensorCamera,
    cluster_instances,
    merge_fragments,
    rank_views,
    read_instances,
)
from steps.instances.__main__ import main as instances_main
from steps.instances.cluster import horizontal_extent, split_oversize, split_wide
from steps.instances.evaluate import read_evaluation_csv
from steps.params import build
from tests.conftest import REPO, TINY_CONFIG

CLASSES = ["background", "chair", "sofa", "plant", "bed", "toilet", "tv_monitor"]

# The values the tiny world runs with (the tiny map is fitted at 1/8 of the sensor resolution,
# so its Gaussians are 2-4 cm apart and an object's surface has gaps of a few cm).
PARAMS = {
    "eps": 0.2, "min_samples": 10, "voxel_size": 0.0, "opacity_floor": 0.3, "min_class_score": 0.0,
    "min_gaussians": 30, "min_extent": 0.1, "merge_gap": 0.0, "max_extent": {}, "split_factor": 0.8, "split_min_eps": 0.0,
    "views": {"max_views": 3, "min_pixels": 400, "stride": 4, "surface_radius": 0.05, "occlusion_tolerance": 0.05,
              "distance_range": [0.5, 2.0], "distance_falloff": 1.0, "target_coverage": 0.1},
    "evaluation": {"min_pixels": 200, "min_share": 0.5, "merge_share": 0.2},
}


def params(**overrides) -> InstanceParams:
    section = json.loads(json.dumps(PARAMS))
    for key, value in overrides.items():
        if isinstance(value, dict):
            section[key].update(value)
        else:
            section[key] = value
    return build(InstanceParams, section, "instances")


# ----------------------------------------------------------------------------- synthetic objects


def box_surface(rng, lo, hi, n) -> np.ndarray:
    """``n`` points uniformly on the surface of the box [lo, hi] (a map's Gaussians lie on surfaces)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    size = hi - lo
    areas = np.array([size[1] * size[2], size[0] * size[2], size[0] * size[1]] * 2)
    face = rng.choice(6, n, p=areas / areas.sum())
    pts = lo + rng.random((n, 3)) * size
    axis = face % 3
    pts[np.arange(n), axis] = np.where(face < 3, lo[axis], hi[axis])
    return pts


# object: (label, box min, box max)
OBJECTS = [
    (1, (0.0, 0.0, 0.0), (0.45, 0.9, 0.45)),    # chair
    (1, (0.75, 0.0, 0.0), (1.2, 0.9, 0.45)),   # chair 0.30 m from the first
    (1, (0.0, 0.0, 0.8), (0.45, 0.9, 1.25)),   # chair 0.35 m behind the first
    (2, (2.0, 0.0, 0.0), (3.8, 0.8, 0.9)),     # sofa
    (3, (0.5, 0.0, 2.0), (0.9, 1.2, 2.4)),     # plant
    (6, (2.2, 0.8, 2.4), (3.0, 1.3, 2.45)),    # thin tv
]


def box_area(lo, hi) -> float:
    x, y, z = np.subtract(hi, lo)
    return 2 * (x * y + y * z + x * z)


def synthetic_map(seed=0, density=1500, outliers=0, label_noise=0.0):
    """(means, opacities, labels, object index per point (-1 = outlier / background)); ``density``
    Gaussians per m² of object surface (a map at 1/4 sensor resolution has ~2000 at 2 m)."""
    rng = np.random.default_rng(seed)
    means, labels, owner = [], [], []
    for k, (label, lo, hi) in enumerate(OBJECTS):
        per_object = int(density * box_area(lo, hi))
        pts = box_surface(rng, lo, hi, per_object) + rng.normal(0, 0.005, (per_object, 3))
        means.append(pts)
        labels.append(np.full(per_object, label))
        owner.append(np.full(per_object, k))
    floor = np.column_stack([rng.uniform(-1, 5, 6000), np.zeros(6000), rng.uniform(-1, 4, 6000)])
    means.append(floor)
    labels.append(np.zeros(6000, int))
    owner.append(np.full(6000, -1))
    if outliers:  # isolated goal-labelled Gaussians anywhere in the room (segmentation noise)
        means.append(np.column_stack([rng.uniform(-1, 5, outliers), rng.uniform(0, 2.5, outliers),
                                      rng.uniform(-1, 4, outliers)]))
        labels.append(rng.integers(1, 7, outliers))
        owner.append(np.full(outliers, -1))
    means, labels, owner = np.concatenate(means), np.concatenate(labels), np.concatenate(owner)
    if label_noise:
        flip = (owner >= 0) & (rng.random(owner.shape[0]) < label_noise)
        labels[flip] = rng.integers(0, 7, int(flip.sum()))
    opacities = rng.uniform(0.5, 1.0, means.shape[0])
    return means, opacities, labels, owner


def assert_one_instance_per_object(instances, owner, purity=1.0):
    found = {}
    for inst in instances:
        objs, counts = np.unique(owner[inst.members], return_counts=True)
        best = int(objs[np.argmax(counts)])
        assert best >= 0, f"instance {inst.id} is made of outliers"
        assert counts.max() / counts.sum() >= purity, f"instance {inst.id} mixes objects {dict(zip(objs, counts))}"
        assert OBJECTS[best][0] == inst.label
        assert best not in found, f"object {best} split into instances {found[best]} and {inst.id}"
        found[best] = inst.id
    missing = set(range(len(OBJECTS))) - set(found)
    assert not missing, f"objects without an instance: {missing}"


def test_dbscan_one_instance_per_object_none_merged():
    means, opacities, labels, owner = synthetic_map()
    instances, stats = cluster_instances(means, opacities, labels, None, CLASSES, params(eps=0.1))
    assert len(instances) == len(OBJECTS)
    assert_one_instance_per_object(instances, owner)
    for inst in instances:  # box and centroid describe the object
        _, lo, hi = OBJECTS[int(np.bincount(owner[inst.members]).argmax())]
        assert np.allclose(inst.box_min, lo, atol=0.03) and np.allclose(inst.box_max, hi, atol=0.03)
        assert np.allclose(inst.centroid, (np.add(lo, hi)) / 2, atol=0.1)
        assert inst.members.dtype == np.int64 and np.all(np.diff(inst.members) > 0)
    assert [i.id for i in instances] == list(range(len(instances)))
    assert stats.per_category["chair"]["instances"] == 3 and stats.per_category["bed"]["instances"] == 0
    # eps larger than the 0.30 m gap merges the two nearest chairs: eps is what separates them
    merged, _ = cluster_instances(means, opacities, labels, None, CLASSES, params(eps=0.32))
    assert sum(i.category == "chair" for i in merged) == 2


def test_fragments_of_one_object_merge_and_copies_side_by_side_do_not():
    """A fine eps cuts each chair into seat and back; merging joins the parts (nearest first) as
    long as the union fits one chair, so two touching copies 0.12 m apart stay two instances."""
    rng = np.random.default_rng(3)
    chairs = []
    for x0 in (0.0, 0.57):  # two 0.45 m chairs, 0.12 m apart
        seat = box_surface(rng, (x0, 0.4, 0.0), (x0 + 0.45, 0.45, 0.45), 1500)
        back = box_surface(rng, (x0, 0.55, 0.40), (x0 + 0.45, 0.95, 0.45), 900)  # 0.10 m above the seat
        chairs += [seat, back]
    means = np.concatenate(chairs)
    owner = np.repeat([0, 0, 1, 1], [c.shape[0] for c in chairs])
    labels = np.ones(means.shape[0], int)
    opacities = np.ones(means.shape[0])
    fine, stats = cluster_instances(means, opacities, labels, None, CLASSES, params(eps=0.06, min_samples=6))
    assert len(fine) == 4 and stats.per_category["chair"]["fragments"] == 4  # seat and back apart
    merged, stats = cluster_instances(means, opacities, labels, None, CLASSES,
                                      params(eps=0.06, min_samples=6, merge_gap=0.25, max_extent={"chair": 0.8}))
    assert len(merged) == 2 and stats.per_category["chair"]["fragments"] == 4
    assert sorted(np.unique(owner[i.members]).tolist() for i in merged) == [[0], [1]]  # one chair each, whole
    assert sum(i.gaussian_count for i in merged) == means.shape[0]
    # Without a size limit the 0.12 m gap between the copies merges them too; without a gap nothing merges.
    unlimited, _ = cluster_instances(means, opacities, labels, None, CLASSES, params(eps=0.06, min_samples=6, merge_gap=0.25))
    assert len(unlimited) == 1
    assert merge_fragments(means, np.zeros(means.shape[0], np.int64), 0.25, 0.8).tolist() == [0] * means.shape[0]
    cluster = np.repeat([0, 1, 2, 3], [c.shape[0] for c in chairs])
    assert np.array_equal(merge_fragments(means, cluster, 0.0, 0.8), cluster)
    joined = merge_fragments(means, np.where(np.arange(means.shape[0]) % 50 == 0, -1, cluster), 0.25, 0.8)
    assert set(np.unique(joined).tolist()) == {-1, 0, 2}  # noise stays noise; a merge keeps the smaller label


def test_touching_copies_in_one_fine_cluster_are_split_by_density():
    """Three chairs 0.05 m apart share one fine DBSCAN cluster per part (seats, backs), which no merge
    can undo; re-clustering a cluster wider than one chair at a smaller eps splits it where the
    copies meet, and the merge then joins each chair's seat and back. A slab of uniform density as
    wide as the row is never split: without a density gap nothing comes apart."""
    rng = np.random.default_rng(7)
    chairs = []
    for x0 in (0.0, 0.5, 1.0):  # 0.45 m chairs, 0.05 m apart: closer than eps 0.06
        seat = box_surface(rng, (x0, 0.4, 0.0), (x0 + 0.45, 0.45, 0.45), 1500)
        back = box_surface(rng, (x0, 0.55, 0.40), (x0 + 0.45, 0.95, 0.45), 900)
        chairs += [seat, back]
    means = np.concatenate(chairs)
    owner = np.repeat([0, 0, 1, 1, 2, 2], [c.shape[0] for c in chairs])
    labels, opacities = np.ones(means.shape[0], int), np.ones(means.shape[0])
    fine = {"eps": 0.06, "min_samples": 6, "merge_gap": 0.25, "max_extent": {"chair": 0.8}}
    unsplit, stats = cluster_instances(means, opacities, labels, None, CLASSES, params(**fine))
    assert stats.per_category["chair"]["fragments"] == 2  # the row of seats and the row of backs
    assert len(unsplit) == 2 and all(len(np.unique(owner[i.members])) == 3 for i in unsplit)
    split, stats = cluster_instances(means, opacities, labels, None, CLASSES, params(**fine, split_min_eps=0.03))
    assert stats.per_category["chair"]["split_fragments"] == 6
    assert sorted(np.unique(owner[i.members]).tolist() for i in split) == [[0], [1], [2]]  # one chair each, whole
    assert sum(i.gaussian_count for i in split) == means.shape[0]
    for inst in split:
        assert horizontal_extent(means[inst.members]) <= 0.8
    # one part wider than max_extent with no gap: a dense slab the size of the row stays whole
    slab = box_surface(rng, (0.0, 0.4, 0.0), (1.45, 0.45, 0.45), 12000)
    assert split_wide(slab, 0.06, 6, 0.0, 0.8, 0.8, 0.03).tolist() == [0] * slab.shape[0]
    # the split labels are 0.. and keep noise as noise
    cluster = np.where(np.arange(means.shape[0]) % 97 == 0, -1, 0)
    parts = split_oversize(means, cluster, 0.06, 6, 0.0, 0.8, 0.8, 0.03)
    assert np.all(parts[cluster < 0] == -1) and set(np.unique(parts[cluster >= 0]).tolist()) == set(range(6))


def test_dbscan_drops_outliers_and_survives_noisy_labels():
    means, opacities, labels, owner = synthetic_map(seed=1, outliers=400, label_noise=0.05)
    # a small spurious blob (a segmentation false positive): dense but fewer than min_gaussians
    rng = np.random.default_rng(5)
    blob = rng.normal((4.5, 1.5, 3.5), 0.02, (20, 3))
    means = np.concatenate([means, blob])
    labels = np.concatenate([labels, np.full(20, 4)])
    owner = np.concatenate([owner, np.full(20, -1)])
    opacities = np.concatenate([opacities, np.full(20, 0.9)])
    instances, stats = cluster_instances(means, opacities, labels, None, CLASSES, params(eps=0.1))
    assert len(instances) == len(OBJECTS)
    assert_one_instance_per_object(instances, owner, purity=0.99)  # an outlier within eps may join
    members = np.concatenate([i.members for i in instances])
    assert (owner[members] == -1).sum() <= 5, "outliers were kept in instances"
    assert stats.per_category["bed"]["dropped_small"] == 1  # the blob
    assert sum(r["noise"] for r in stats.per_category.values()) >= 350


def test_opacity_floor_class_score_and_voxels():
    means, opacities, labels, owner = synthetic_map(seed=2)
    faint = owner == 4  # the plant's Gaussians are all faint
    opacities = np.where(faint, 0.1, opacities)
    instances, _ = cluster_instances(means, opacities, labels, None, CLASSES, params(eps=0.1))
    assert [i.category for i in instances].count("plant") == 0
    scores = np.full((means.shape[0], 7), 0.1)
    scores[np.arange(means.shape[0]), labels] = np.where(owner == 3, 0.3, 0.9)  # unsure about the sofa
    instances, _ = cluster_instances(means, np.full(means.shape[0], 0.9), labels, scores, CLASSES,
                                     params(eps=0.1, min_class_score=0.5))
    assert "sofa" not in [i.category for i in instances] and len(instances) == len(OBJECTS) - 1
    # pooling into 2 cm voxels gives the same instances
    plain, _ = cluster_instances(means, np.full(means.shape[0], 0.9), labels, None, CLASSES, params(eps=0.1))
    pooled, _ = cluster_instances(means, np.full(means.shape[0], 0.9), labels, None, CLASSES,
                                  params(eps=0.1, voxel_size=0.02))
    assert [(i.category, i.gaussian_count) for i in plain] == [(i.category, i.gaussian_count) for i in pooled]
    assert all(np.array_equal(a.members, b.members) for a, b in zip(plain, pooled))


def test_clustering_is_deterministic():
    means, opacities, labels, _ = synthetic_map(seed=3, outliers=200, label_noise=0.05)
    a, _ = cluster_instances(means, opacities, labels, None, CLASSES, params(eps=0.1))
    b, _ = cluster_instances(means.copy(), opacities.copy(), labels.copy(), None, CLASSES, params(eps=0.1))
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert (x.id, x.category) == (y.id, y.category) and np.array_equal(x.members, y.members)
        assert np.array_equal(x.centroid, y.centroid)


# ----------------------------------------------------------------------------- synthetic views

W, H, HFOV = 96, 72, 70.0
CAMERA = SensorCamera(intrinsics(W, H, HFOV), W, H, 0.1, 10.0)


def habitat_c2w(eye, target) -> np.ndarray:
    c2w = np.eye(4)
    c2w[:3, :3] = look_at_rotation(np.asarray(eye, float), np.asarray(target, float))
    c2w[:3, 3] = eye
    return c2w


def box_depth(c2w, boxes) -> np.ndarray:
    """Planar depth [H, W] of axis-aligned boxes seen by the camera (ray-slab intersection)."""
    k = CAMERA.intrinsics
    v, u = np.meshgrid(np.arange(H) + 0.5, np.arange(W) + 0.5, indexing="ij")
    d_cv = np.stack([(u - k[0, 2]) / k[0, 0], (v - k[1, 2]) / k[1, 1], np.ones_like(u)], -1)
    r_cv = c2w[:3, :3] @ np.diag([1.0, -1.0, -1.0])  # OpenCV camera axes in world
    dirs = d_cv @ r_cv.T  # world direction per pixel, with camera z = 1 (t = planar depth)
    depth = np.full((H, W), CAMERA.depth_max)
    origin = c2w[:3, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        for lo, hi in boxes:
            t0 = (np.asarray(lo) - origin) / dirs
            t1 = (np.asarray(hi) - origin) / dirs
            near = np.nanmax(np.minimum(t0, t1), axis=-1)
            far = np.nanmin(np.maximum(t0, t1), axis=-1)
            hit = (far >= near) & (near > 0)
            depth = np.where(hit & (near < depth), near, depth)
    return np.clip(depth, CAMERA.depth_min, CAMERA.depth_max).astype(np.float32)


OBJECT = ((-0.25, 0.0, -0.25), (0.25, 0.6, 0.25))
OCCLUDER = ((0.6, 0.0, -0.8), (0.7, 2.0, 0.8))  # a wall between the +x camera and the object
CENTRE = (0.0, 0.3, 0.0)
RIG = {  # frame index: (eye, target)
    0: ((0.0, 0.9, 1.4), CENTRE),          # goal-like: 1.5 m, centred, whole, unoccluded
    1: ((0.0, 1.2, 4.8), CENTRE),          # far: 4.9 m
    2: ((0.0, 0.9, 1.4), (0.9, 0.3, 0.0)),  # the object at the left border, partly outside the frame
    3: ((1.6, 0.9, 0.0), CENTRE),          # behind the occluding wall
    4: ((0.0, 0.9, 1.4), (0.0, 0.9, 3.0)),  # looking away
    5: ((0.0, 0.5, 0.5), CENTRE),          # so close that the object overflows the frame
}


def rig_frames(with_occluder=True):
    boxes = [OBJECT] + ([OCCLUDER] if with_occluder else [])
    return [DepthFrame(i, habitat_c2w(*pose), box_depth(habitat_c2w(*pose), boxes)) for i, pose in RIG.items()]


def rig_instance():
    rng = np.random.default_rng(0)
    means = box_surface(rng, *OBJECT, 3000)
    labels = np.full(3000, 1)
    instances, _ = cluster_instances(means, np.ones(3000), labels, None, CLASSES, params(eps=0.1))
    assert len(instances) == 1
    return means, instances


def test_best_view_is_the_goal_like_one_and_occluded_views_are_not_candidates():
    means, instances = rig_instance()
    vp = params(views={"max_views": 10, "min_pixels": 50, "stride": 2}).views
    views = rank_views(instances, means, rig_frames(), CAMERA, vp)[0]
    by_frame = {v.frame: v for v in views}
    assert views[0].frame == 0, [(v.frame, round(v.score, 3)) for v in views]
    best = views[0]
    assert best.whole == 1.0 and best.visible > 0.4 and best.distance_factor == 1.0 and best.centrality > 0.9
    assert 3 not in by_frame and 4 not in by_frame  # occluded by the wall; looking away
    assert by_frame[1].distance_factor < 0.1 and by_frame[1].coverage < best.coverage
    assert by_frame[2].whole < 0.9 and by_frame[2].centrality < best.centrality
    assert by_frame[5].whole < 0.9
    assert all(v.score < best.score for v in views[1:])
    # the best view really sees the object: its pixels are the object's depth in that frame
    frame = rig_frames()[0]
    obj_only = box_depth(frame.c2w, [OBJECT])
    assert abs(best.coverage - (obj_only < CAMERA.depth_max).mean()) < 0.03
    # without the wall, the +x view sees the object (the occlusion test is what removed it)
    views = rank_views(instances, means, rig_frames(with_occluder=False), CAMERA, vp)[0]
    assert 3 in {v.frame for v in views}
    # max_views keeps the best ones
    top2 = rank_views(instances, means, rig_frames(), CAMERA, params(views={"max_views": 2, "min_pixels": 50,
                                                                            "stride": 2}).views)[0]
    assert [v.frame for v in top2] == [v.frame for v in rank_views(instances, means, rig_frames(), CAMERA, vp)[0][:2]]


def test_partial_occlusion_lowers_visibility():
    means, instances = rig_instance()
    half_wall = ((-0.6, 0.0, 0.6), (0.0, 2.0, 0.7))  # hides the left half of the object from frame 0
    eye, target = RIG[0]
    c2w = habitat_c2w(eye, target)
    vp = params(views={"max_views": 10, "min_pixels": 50, "stride": 2}).views
    clear = rank_views(instances, means, [DepthFrame(0, c2w, box_depth(c2w, [OBJECT]))], CAMERA, vp)[0][0]
    hidden = rank_views(instances, means, [DepthFrame(0, c2w, box_depth(c2w, [OBJECT, half_wall]))], CAMERA, vp)[0][0]
    assert hidden.visible < 0.75 * clear.visible and hidden.coverage < 0.75 * clear.coverage
    assert hidden.score < clear.score


# ----------------------------------------------------------------------------- bad input


def test_bad_inputs_name_the_file(tmp_path, capsys):
    missing = tmp_path / "nope.pt"
    rc = instances_main(["--checkpoint", str(missing), "--observations", str(tmp_path / "obs.h5"),
                         "--out", str(tmp_path / "instances.h5"), "--instances-json", json.dumps(PARAMS)])
    assert rc == 2 and str(missing) in capsys.readouterr().err
    assert not (tmp_path / "instances.h5").exists()
    text = tmp_path / "garbage.pt"
    text.write_text("not a checkpoint")
    rc = instances_main(["--checkpoint", str(text), "--observations", str(tmp_path / "obs.h5"),
                         "--out", str(tmp_path / "instances.h5"), "--instances-json", json.dumps(PARAMS)])
    assert rc == 2 and str(text) in capsys.readouterr().err
    with pytest.raises(InstancesFileError, match="nope.h5"):
        read_instances(tmp_path / "nope.h5")
    with pytest.raises(InstancesFileError, match="garbage.pt"):
        read_instances(text)
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f.attrs["format"] = "gaussnav-observations"
    with pytest.raises(InstancesFileError, match="other.h5.*format"):
        read_instances(other)
    bad = {**PARAMS, "eps": "wide"}
    rc = instances_main(["--checkpoint", str(text), "--observations", str(tmp_path / "obs.h5"),
                         "--out", str(tmp_path / "instances.h5"), "--instances-json", json.dumps({"bogus": 1, **bad})])
    assert rc == 2 and "instances.bogus" in capsys.readouterr().err


# ----------------------------------------------------------------------------- the tiny world's map


@pytest.fixture(scope="module")
def tiny_map(tiny_map_rule, tiny_exploration):
    """(checkpoint, observation store) of the tiny world's map (session fixture: the workflow's rule)."""
    return tiny_map_rule / "gaussians.pt", tiny_exploration / "observations.h5"


@pytest.fixture(scope="module")
def tiny_instances(tiny_map, tmp_path_factory):
    checkpoint, observations = tiny_map
    out = tmp_path_factory.mktemp("tiny_instances")
    args = ["--checkpoint", str(checkpoint), "--observations", str(observations), "--out", str(out / "instances.h5"),
            "--evaluation-csv", str(out / "instances_eval.csv"), "--figure", str(out / "instances.png"),
            "--configfile", str(REPO / "config" / "config.yaml"), str(TINY_CONFIG),
            "--instances-json", json.dumps(PARAMS)]
    assert instances_main(args) == 0
    return out, args


def test_tiny_map_instances_match_the_true_objects(tiny_instances):
    out, _ = tiny_instances
    rows = {r["category"]: r for r in read_evaluation_csv(out / "instances_eval.csv")}
    overall = rows.pop("overall")
    assert set(rows) == set(CLASSES[1:])
    assert int(overall["true_seen"]) >= 5
    # Every seen object but at most one found (the tiny map is fitted at 60 x 80: an object seen in one or two
    # frames can stay too sparse for a cluster), at most one merge, nothing wrong. The scene's two plants
    # (objects 32 and 35, 0.95 m wide) stand with interleaved foliage, their boxes overlapping by 0.25 x 0.22 m;
    # whether the 60 x 80 fit separates them depends on the exploration's frames (the retrace escape's
    # exploration, 261 steps, merges them; backtrack's, 257 steps, did not). Nothing else may merge.
    assert int(overall["found"]) >= int(overall["true_seen"]) - 1, overall
    assert int(overall["merges"]) <= 1, overall
    for row in rows.values():
        assert int(row["found"]) >= int(row["true_seen"]) - 1, row
        assert int(row["merges"]) <= (1 if row["category"] == "plant" else 0), row
        assert int(row["correct"]) == int(row["instances"]), row
    assert int(overall["splits"]) <= 1, overall
    assert (out / "instances.png").stat().st_size > 10_000


def test_tiny_map_best_view_sees_the_instance(tiny_instances, tiny_map):
    from steps.explore.store import ObservationReader

    out, _ = tiny_instances
    checkpoint, observations = tiny_map
    result = read_instances(out / "instances.h5")
    assert len(result) >= 5 and result.attrs["instance_count"] == len(result)
    import torch

    means = torch.load(checkpoint, weights_only=True)["means"].double().numpy()
    with ObservationReader(observations) as reader:
        categories = reader.semantic_categories()
        training = set(result.attrs["candidate_frames"])
        whole = []
        for inst, views in zip(result.instances, result.views):
            assert views, f"instance {inst.id} has no view"
            assert [v.score for v in views] == sorted((v.score for v in views), reverse=True)
            assert all(v.frame in training for v in views)
            best = views[0]
            semantic = reader[best.frame].semantic
            # the object most of the instance's members land on in that frame is of its category
            # and covers a good share of the frame
            ids, counts = np.unique(semantic, return_counts=True)
            shown = {int(i): int(c) for i, c in zip(ids, counts) if categories.get(int(i)) == inst.category}
            assert shown, f"instance {inst.id} ({inst.category}): best frame {best.frame} shows no {inst.category}"
            assert max(shown.values()) >= 0.01 * semantic.size
            assert best.pixels >= 400 and best.whole > 0.25 and best.visible > 0.5
            whole.append(best.whole)
            assert np.allclose(inst.centroid, means[inst.members].mean(axis=0))
    # Most best views hold the whole instance; a few large ones (a bed, a sofa suite whose pieces
    # stand close) never fit one frame of the small tiny rooms.
    assert np.mean(np.asarray(whole) > 0.5) >= 0.8, whole


def test_tiny_map_stage_is_deterministic(tiny_instances, tmp_path):
    out, args = tiny_instances
    again = [a.replace(str(out), str(tmp_path)) for a in args]
    assert instances_main(again) == 0
    a, b = read_instances(out / "instances.h5"), read_instances(tmp_path / "instances.h5")
    assert len(a) == len(b)
    for x, y in zip(a.instances, b.instances):
        assert (x.category, x.gaussian_count) == (y.category, y.gaussian_count)
        assert np.array_equal(x.members, y.members)
    assert a.views == b.views
    assert (out / "instances_eval.csv").read_text() == (tmp_path / "instances_eval.csv").read_text()
    assert not math.isnan(a.views[0][0].score)


def test_bad_observation_store_names_the_file(tiny_map, tmp_path, capsys):
    checkpoint, _ = tiny_map
    store = tmp_path / "observations.h5"
    store.write_bytes(b"\x89HDF\r\n not really")
    rc = instances_main(["--checkpoint", str(checkpoint), "--observations", str(store), "--out",
                         str(tmp_path / "instances.h5"), "--instances-json", json.dumps(PARAMS)])
    assert rc == 2 and str(store) in capsys.readouterr().err
    assert not (tmp_path / "instances.h5").exists()
