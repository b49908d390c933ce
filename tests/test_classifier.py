"""The goal classifier: goal-like views of the tiny world by the episode generator's rules, training
on them, deterministic prediction of the tiny world's goal images, the report, and the weights rule.

Everything runs on the tiny world (built by the workflow once per session) at toy sizes: 64 px views,
a ResNet-18 at 32 px, two short epochs.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pandas as pd
import pytest
import torch
import torchvision

from steps import config as cfg
from steps.classifier.__main__ import main as classifier_main
from steps.classifier.data import ViewSet, balanced_epoch, load_view_set, split_by_object
from steps.classifier.metrics import scores
from steps.classifier.model import WeightsFileError, build_model
from steps.classifier.params import ModelParams
from steps.classifier.predict import ModelFileError, apply_prior, class_prior, load_model, probabilities
from steps.classifier.report import PREDICTION_COLUMNS
from steps.classifier.views import ViewsFileError, read_views
from steps.datasets.iin import GOAL_CATEGORIES
from steps.goals import read_goal_images
from steps.goals.__main__ import main as goals_main
from steps.world.__main__ import main as world_main
from steps.world.episodes import goal_camera, image_goals
from steps.world.files import goal_objects, load_mesh_objects, load_metadata
from steps.world.goal_views import area_downsample, goal_view_params, object_seed
from steps.world.navgrid import NavGrid
from steps.world.params import episode_params
from steps.world.render import MeshRenderer

TINY_DATA = {"views_per_category": 8, "max_views_per_object": 4, "candidates_per_view": 20, "image_size": 64,
             "supersample": 2, "retexture_share": 0.5, "retexture_sets": 2, "seed": 0}
TINY_TRAIN = {
    "model": {"arch": "resnet18", "input_size": 32, "weights": ""},
    "train": {"epochs": 2, "images_per_epoch": 48, "batch_size": 16, "holdout_views_per_object": 2, "patience": 2},
}


def tiny_config_json(tiny_world, classifier: dict | None = None) -> str:
    overlay = {"classifier": {"data": TINY_DATA, **(classifier or {})}}
    return json.dumps(cfg.merge(tiny_world.config, overlay))


@pytest.fixture(scope="module")
def tiny_views(tiny_world, tmp_path_factory):
    out = tmp_path_factory.mktemp("classifier") / "views.h5"
    rc = world_main(["goal-views", "--split", tiny_world.split, "--scene", tiny_world.scene,
                     "--scene-dir", str(tiny_world.scene_paths.directory), "--out", str(out), "--no-progress",
                     "--config-json", tiny_config_json(tiny_world)])
    assert rc == 0
    return out


@pytest.fixture(scope="module")
def tiny_goal_images(tiny_world, tmp_path_factory):
    out = tmp_path_factory.mktemp("classifier_goals") / "goal_images.h5"
    content = tiny_world.episodes_root / tiny_world.split / "content" / f"{tiny_world.scene}.json.gz"
    rc = goals_main(["--episodes", str(content), "--scene-dir", str(tiny_world.scene_paths.directory),
                     "--out", str(out), "--config-json", json.dumps(tiny_world.config)])
    assert rc == 0
    return out


@pytest.fixture(scope="module")
def tiny_model(tiny_world, tiny_views, tmp_path_factory):
    folder = tmp_path_factory.mktemp("classifier_model")
    rc = classifier_main(["train", "--views", str(tiny_views), "--out-model", str(folder / "model.pt"),
                          "--out-history", str(folder / "training.csv"), "--threads", "1", "--no-progress",
                          "--config-json", tiny_config_json(tiny_world, TINY_TRAIN)])
    assert rc == 0
    return folder


# ----------------------------------------------------------------------------- the views (world side)


def test_views_are_the_episode_generators_image_goals(tiny_world, tiny_views):
    """Each object's views are exactly what ``episodes.image_goals`` accepts with the view budget."""
    views = read_views(tiny_views)
    config = cfg.parse_config_json(tiny_config_json(tiny_world))
    params = goal_view_params(config)
    episode = episode_params(config)
    rules = config["world"]["episodes"]
    objects = {o.object_id: o for o in goal_objects(load_metadata(tiny_world.scene_paths.scene_json), GOAL_CATEGORIES)}
    grid = NavGrid.load(tiny_world.scene_paths.navgrid)
    renderer = MeshRenderer(load_mesh_objects(tiny_world.scene_paths.glb))
    scene_seed = cfg.scene_seed(config, tiny_world.split, 0)
    assert len(views) > 0 and views.images.shape[1:] == (TINY_DATA["image_size"],) * 2 + (3,)
    assert views.images.std() > 10  # rendered content, not a blank canvas
    try:
        for object_id, requested in zip(views.objects["object_id"], views.objects["requested"]):
            obj = objects[int(object_id)]
            budget = dataclasses.replace(episode, image_goals_per_object=int(requested),
                                         image_goal_candidates=int(requested) * params.candidates_per_view,
                                         image_size=params.image_size)
            rng = object_seed(int(config["seed"]), params, scene_seed, obj.object_id)
            cameras = image_goals(rng, obj, grid, renderer, budget)
            rows = np.flatnonzero(views.object_id == object_id)
            assert len(rows) == len(cameras)
            assert all(views.category[r] == obj.category for r in rows)
            np.testing.assert_allclose(views.position[rows].reshape(-1, 3), np.array([c.position for c in cameras]).reshape(-1, 3))
            np.testing.assert_allclose(views.rotation[rows].reshape(-1, 4), np.array([c.rotation for c in cameras]).reshape(-1, 4))
            min_frame = rules["frame_coverage_base"] + rules["frame_coverage_slope"] * obj.surface_area
            assert np.all(views.frame_coverage[rows] > min_frame)
            assert np.all(views.object_coverage[rows] > rules["min_object_coverage"])
            assert np.all((rules["hfov_range"][0] <= views.hfov[rows]) & (views.hfov[rows] <= rules["hfov_range"][1]))
            # The first views show the scene as it is, the last retexture_share of them a retextured copy.
            original = len(rows) - int(round(params.retexture_share * len(rows)))
            size = params.image_size * params.supersample
            for k, (row, camera) in enumerate(zip(rows, cameras)):
                rgb = area_downsample(renderer.render(goal_camera(camera), size, size, float(camera.hfov)).rgb,
                                      params.supersample)
                assert np.array_equal(rgb, views.images[row]) == (k < original)
    finally:
        renderer.release()


def test_views_are_balanced_and_capped(tiny_world, tiny_views):
    views = read_views(tiny_views)
    table = views.objects
    goal_objects = [o for o in load_metadata(tiny_world.scene_paths.scene_json)["objects"]
                    if o["category"] in GOAL_CATEGORIES]
    assert sorted(table["object_id"].tolist()) == sorted(o["object_id"] for o in goal_objects)
    for category in set(table["category"]):
        mine = [k for k, c in enumerate(table["category"]) if c == category]
        expected = min(TINY_DATA["max_views_per_object"], math.ceil(TINY_DATA["views_per_category"] / len(mine)))
        assert all(table["requested"][k] == expected for k in mine)
    assert np.all(table["accepted"] <= table["requested"])
    counts = {int(o): int((views.object_id == o).sum()) for o in table["object_id"]}
    assert counts == {int(o): int(a) for o, a in zip(table["object_id"], table["accepted"])}


def test_views_are_deterministic(tiny_world, tiny_views, tmp_path):
    again = tmp_path / "again.h5"
    assert world_main(["goal-views", "--split", tiny_world.split, "--scene", tiny_world.scene,
                       "--scene-dir", str(tiny_world.scene_paths.directory), "--out", str(again), "--no-progress",
                       "--config-json", tiny_config_json(tiny_world)]) == 0
    a, b = read_views(tiny_views), read_views(again)
    np.testing.assert_array_equal(a.images, b.images)
    np.testing.assert_array_equal(a.position, b.position)


def test_goal_views_cli_names_a_missing_scene_file(tiny_world, tmp_path, capsys):
    rc = world_main(["goal-views", "--split", tiny_world.split, "--scene", tiny_world.scene,
                     "--scene-dir", str(tmp_path / "nowhere"), "--out", str(tmp_path / "v.h5"),
                     "--config-json", tiny_config_json(tiny_world)])
    assert rc == 2
    assert "nowhere" in capsys.readouterr().err
    assert not (tmp_path / "v.h5").exists()


# ----------------------------------------------------------------------------- data handling


def synthetic_view_set(objects_per_category: list[int], views_per_object: int = 3) -> ViewSet:
    labels, keys = [], []
    for label, n in enumerate(objects_per_category):
        for o in range(n):
            labels += [label] * views_per_object
            keys += [f"S_{label}{o}"] * views_per_object
    return ViewSet(np.zeros((len(labels), 8, 8, 3), np.uint8), np.array(labels), keys, ["synthetic"])


def test_holdout_takes_whole_objects():
    views = synthetic_view_set([5, 2, 1, 10, 3, 4])
    train, held = split_by_object(views, 0.2, np.random.default_rng(0))
    assert set(train).isdisjoint(held) and len(train) + len(held) == len(views)
    train_objects = {views.object_keys[r] for r in train}
    held_objects = {views.object_keys[r] for r in held}
    assert train_objects.isdisjoint(held_objects)
    # Whole objects: every view of a held-out object is held out.
    assert all(views.object_keys[r] in held_objects for r in range(len(views)) if r not in set(train))
    held_per_category = views.objects_per_category(held)
    assert held_per_category == {"chair": 1, "sofa": 1, "plant": 0, "bed": 2, "toilet": 1, "tv_monitor": 1}


def test_balanced_epoch_draws_each_category_equally():
    views = synthetic_view_set([5, 1, 2, 1, 1, 1], views_per_object=4)
    rows = np.arange(len(views))
    order = balanced_epoch(views.labels, rows, 60, np.random.default_rng(0))
    assert np.bincount(views.labels[order], minlength=6).tolist() == [10] * 6
    # A category with fewer views than its share still shows each of them (whole passes first).
    assert set(order[views.labels[order] == 1]) == set(np.flatnonzero(views.labels == 1))


def test_scores_per_category_and_balanced():
    true = np.array([0, 0, 0, 0, 1, 1, 2])
    predicted = np.array([0, 0, 0, 1, 1, 0, 2])
    s = scores(true, predicted)
    assert s.accuracy == pytest.approx(5 / 7)
    np.testing.assert_allclose(s.per_category[:3], [0.75, 0.5, 1.0])
    assert np.all(np.isnan(s.per_category[3:]))
    assert s.balanced_accuracy == pytest.approx((0.75 + 0.5 + 1.0) / 3)


def test_load_view_set_names_a_bad_file(tmp_path):
    bad = tmp_path / "bad.h5"
    bad.write_bytes(b"not hdf5")
    with pytest.raises(ViewsFileError, match="bad.h5"):
        load_view_set([bad])


# ----------------------------------------------------------------------------- the model


def test_missing_weights_file_fails_naming_it(tiny_world, tiny_views, tmp_path, capsys):
    missing = tmp_path / "weights" / "resnet18_imagenet.pth"
    with pytest.raises(WeightsFileError, match="resnet18_imagenet.pth"):
        build_model(ModelParams("resnet18", 32, str(missing)), 6)
    overrides = {**TINY_TRAIN, "model": {**TINY_TRAIN["model"], "weights": str(missing)}}
    rc = classifier_main(["train", "--views", str(tiny_views), "--out-model", str(tmp_path / "m.pt"),
                          "--out-history", str(tmp_path / "h.csv"), "--no-progress",
                          "--config-json", tiny_config_json(tiny_world, overrides)])
    assert rc == 2
    assert str(missing) in capsys.readouterr().err
    assert not (tmp_path / "m.pt").exists() and not (tmp_path / "h.csv").exists()


def test_local_weights_are_loaded_into_the_backbone(tmp_path):
    torch.manual_seed(1)
    imagenet = torchvision.models.resnet18(weights=None)  # stands in for an ImageNet state dict
    path = tmp_path / "resnet18.pth"
    torch.save(imagenet.state_dict(), path)
    torch.manual_seed(2)
    model = build_model(ModelParams("resnet18", 32, str(path)), 6)
    torch.testing.assert_close(model.conv1.weight, imagenet.conv1.weight)
    torch.testing.assert_close(model.layer4[1].bn2.running_var, imagenet.layer4[1].bn2.running_var)
    assert model.fc.out_features == 6
    with pytest.raises(WeightsFileError, match="does not fit"):
        build_model(ModelParams("resnet34", 32, str(path)), 6)


# ----------------------------------------------------------------------------- training, prediction, report


def test_training_writes_a_model_and_its_history(tiny_model):
    history = pd.read_csv(tiny_model / "training.csv")
    assert list(history["epoch"]) == [1, 2]
    assert np.all(np.isfinite(history["train_loss"]))
    classifier = load_model(tiny_model / "model.pt")
    assert classifier.arch == "resnet18" and classifier.input_size == 32
    info = classifier.info
    assert set(info["train_objects"]).isdisjoint(info["holdout_objects"])
    assert info["best_epoch"] == history.loc[history["best"] == 1, "epoch"].max()  # the last epoch that improved


def test_training_is_deterministic(tiny_world, tiny_views, tiny_model, tmp_path):
    rc = classifier_main(["train", "--views", str(tiny_views), "--out-model", str(tmp_path / "model.pt"),
                          "--out-history", str(tmp_path / "training.csv"), "--threads", "1", "--no-progress",
                          "--config-json", tiny_config_json(tiny_world, TINY_TRAIN)])
    assert rc == 0
    a = load_model(tiny_model / "model.pt").model.state_dict()
    b = load_model(tmp_path / "model.pt").model.state_dict()
    for key in a:
        torch.testing.assert_close(a[key], b[key], rtol=0, atol=0)


def test_prediction_is_deterministic_and_reported(tiny_model, tiny_goal_images, tmp_path):
    outs = [tmp_path / "a" / "goal_predictions.csv", tmp_path / "b" / "goal_predictions.csv"]
    for out in outs:
        assert classifier_main(["predict", "--model", str(tiny_model / "model.pt"), "--goal-images",
                                str(tiny_goal_images), "--out", str(out), "--threads", "1"]) == 0
    assert outs[0].read_bytes() == outs[1].read_bytes()
    table = pd.read_csv(outs[0], dtype={"goal_object_id": str})
    goals = read_goal_images(tiny_goal_images, images=False)
    assert list(table.columns) == list(PREDICTION_COLUMNS)
    assert list(table["goal_object_id"]) == goals.goal_object_id
    probs = table[[f"p_{c}" for c in GOAL_CATEGORIES]].to_numpy()
    np.testing.assert_allclose(probs.sum(axis=1), 1.0, atol=1e-5)
    assert list(table["predicted_category"]) == [GOAL_CATEGORIES[k] for k in probs.argmax(axis=1)]

    csv, png = tmp_path / "accuracy.csv", tmp_path / "confusion.png"
    assert classifier_main(["report", "--predictions", str(outs[0]), "--goal-images", str(tiny_goal_images),
                            "--out-csv", str(csv), "--out-png", str(png)]) == 0
    report = pd.read_csv(csv).set_index("category")
    correct = np.array(table["predicted_category"]) == np.array(goals.category)
    assert report.loc["all", "accuracy"] == pytest.approx(correct.mean())
    assert report.loc["all", "images"] == len(goals)
    for c in GOAL_CATEGORIES:
        mine = np.array(goals.category) == c
        assert report.loc[c, "images"] == mine.sum()
        assert report.loc[c, "correct"] == (correct & mine).sum()
    assert png.stat().st_size > 1000


def test_predictions_are_weighted_by_the_training_objects_prior(tiny_model, tiny_goal_images, tmp_path, capsys):
    """classifier.predict.prior: objects multiplies the class-balanced output by the training objects'
    category shares (+1 each) and renormalises; uniform leaves it as it is; a model file without the
    counts is refused with a message naming it."""
    classifier = load_model(tiny_model / "model.pt")
    counts = classifier.info["objects_per_category"]
    assert set(counts) == set(GOAL_CATEGORIES) and sum(counts.values()) >= 1
    prior = class_prior(classifier, "objects", tiny_model / "model.pt")
    expected = np.array([counts[c] + 1.0 for c in GOAL_CATEGORIES])
    np.testing.assert_allclose(prior, expected / expected.sum())
    np.testing.assert_allclose(class_prior(classifier, "uniform"), np.full(6, 1 / 6))
    raw = np.array([[0.5, 0.1, 0.1, 0.1, 0.1, 0.1], [0.1, 0.1, 0.1, 0.1, 0.1, 0.5]])
    weighted = apply_prior(raw, np.array([0.5, 0.1, 0.1, 0.1, 0.1, 0.1]))
    np.testing.assert_allclose(weighted.sum(axis=1), 1.0)
    np.testing.assert_allclose(weighted[1, 0] / weighted[1, 5], (0.1 * 0.5) / (0.5 * 0.1))  # Bayes: likelihood x prior
    assert weighted[0].argmax() == 0 and weighted[0, 0] > raw[0, 0]
    # The CLI: uniform gives the network's softmax, objects the weighted one.
    goals = read_goal_images(tiny_goal_images)
    net = probabilities(classifier.model, goals.images, classifier.input_size)
    for kind, want in (("uniform", net), ("objects", apply_prior(net, prior))):
        out = tmp_path / f"{kind}.csv"
        config_json = json.dumps({"classifier": {"train": {"device": "cpu"}, "predict": {"prior": kind}}})  # the job config
        assert classifier_main(["predict", "--model", str(tiny_model / "model.pt"), "--goal-images", str(tiny_goal_images),
                                "--out", str(out), "--threads", "1", "--config-json", config_json]) == 0
        table = pd.read_csv(out)
        np.testing.assert_allclose(table[[f"p_{c}" for c in GOAL_CATEGORIES]].to_numpy(), want, atol=2e-6)
    # A model file from before the prior: refused, naming the file.
    payload = torch.load(tiny_model / "model.pt", weights_only=True)
    del payload["info"]["objects_per_category"]
    old = tmp_path / "old_model.pt"
    torch.save(payload, old)
    with pytest.raises(ModelFileError, match="old_model.pt.*objects_per_category"):
        class_prior(load_model(old), "objects", old)


def test_report_refuses_predictions_of_other_goal_images(tiny_model, tiny_goal_images, tmp_path, capsys):
    out = tmp_path / "goal_predictions.csv"
    assert classifier_main(["predict", "--model", str(tiny_model / "model.pt"), "--goal-images",
                            str(tiny_goal_images), "--out", str(out)]) == 0
    table = pd.read_csv(out, dtype={"goal_object_id": str})
    table.loc[0, "goal_object_id"] = "999999"
    table.to_csv(out, index=False)
    rc = classifier_main(["report", "--predictions", str(out), "--goal-images", str(tiny_goal_images),
                          "--out-csv", str(tmp_path / "r.csv"), "--out-png", str(tmp_path / "r.png")])
    assert rc == 2
    assert "999999" in capsys.readouterr().err
    assert not (tmp_path / "r.csv").exists()
