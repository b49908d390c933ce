"""Goal-classifier accuracy against the amount of training data, and the time it takes.

    OMP_WAIT_POLICY=passive python bench/bench_classifier.py --views V1.h5 V2.h5 ... \\
        --goal-images results/val/*/goal_images.h5 [--all-goals-cache /tmp/val_all_goals.npz] \\
        [--objects 1.0 0.5] [--views-per-object 80 20] [--override '{"train": {"epochs": 8}}'] [--threads 2] \\
        [--episodes results/world/episodes/val/content/*.json.gz --dominant]

Trains the configured classifier (config/config.yaml's ``classifier`` section, ``--override``
deep-merged over it) on subsets of the views files: a share of each category's objects (always at
least one) and at most so many views per object. Each trained model is scored on the val goal
images (the episodes' ones, ``goal_images.h5``) and, with ``--all-goals-cache``, on every image goal
of the val goals (rendered once with the built-in simulator from ``--episodes`` and cached),
a larger sample of the same distribution. Prints one table row per subset. ``--dominant`` also
scores a reference rule without training: the goal category that covers most of each image.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from steps import config as cfg  # noqa: E402
from steps.classifier.data import ViewSet, load_view_set  # noqa: E402
from steps.classifier.metrics import scores  # noqa: E402
from steps.classifier.params import classifier_params  # noqa: E402
from steps.classifier.predict import probabilities  # noqa: E402
from steps.classifier.train import train_classifier  # noqa: E402
from steps.datasets.iin import GOAL_CATEGORIES  # noqa: E402
from steps.goals import read_goal_images  # noqa: E402


def subset(views: ViewSet, object_share: float, views_per_object: int, seed: int) -> ViewSet:
    """A share of each category's objects (at least one) and their first views."""
    rng = np.random.default_rng(seed)
    keep_rows = []
    for label in range(len(GOAL_CATEGORIES)):
        objects = sorted({views.object_keys[r] for r in np.flatnonzero(views.labels == label)})
        chosen = [objects[i] for i in rng.permutation(len(objects))[: max(1, int(round(object_share * len(objects))))]]
        for key in chosen:
            rows = [r for r, k in enumerate(views.object_keys) if k == key][:views_per_object]
            keep_rows += rows
    rows = np.array(sorted(keep_rows))
    return ViewSet(views.images[rows], views.labels[rows], [views.object_keys[r] for r in rows], views.sources)


def val_image_goals(episodes: list[Path], scene_root: Path):
    """Yield (simulator, goal, image goal) for every image goal of the val goals, scene by scene
    (one simulator open at a time): the order of :func:`all_val_goals` and :func:`dominant_categories`."""
    from steps.datasets.iin import read_scene_episodes
    from steps.sim.builtin import BuiltinSimulator
    from steps.sim.params import simulator_params
    from steps.world.files import ScenePaths

    config = cfg.load(cfg.DEFAULT_CONFIG_PATH)
    for path in episodes:
        content = read_scene_episodes(path)
        scene = path.name.split(".")[0]
        with BuiltinSimulator(simulator_params(config), ScenePaths(scene_root / scene, scene)) as sim:
            for goal in content.goals.values():
                for image_goal in goal.image_goals:
                    yield sim, goal, image_goal


def all_val_goals(episodes: list[Path], scene_root: Path, cache: Path) -> tuple[np.ndarray, np.ndarray]:
    """Every image goal of the val goals: (uint8 [M, H, W, 3], labels int [M]), cached in ``cache``."""
    if cache.is_file():
        data = np.load(cache)
        return data["images"], data["labels"]
    images, labels = [], []
    for sim, goal, image_goal in val_image_goals(episodes, scene_root):
        images.append(sim.render_goal_image(image_goal))
        labels.append(GOAL_CATEGORIES.index(goal.object_category))
    images, labels = np.stack(images), np.array(labels)
    np.savez(cache, images=images, labels=labels)
    return images, labels


def dominant_categories(episodes: list[Path], scene_root: Path, size: int = 128
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per image goal of the val goals (the order of :func:`all_val_goals`): the goal category whose
    objects cover the most pixels of the simulator's object-id image at ``size`` px (-1: none
    shown), its true category and how many goal categories the image shows. A classifier that
    finds every category in the image but cannot know which object the episode means does about
    as well as this rule: a reference, not a bound."""
    from steps.world.episodes import goal_camera

    dominant, labels, shown = [], [], []
    lut, lut_of = None, None  # object id -> category index + 1 (0: no goal category), per simulator
    for sim, goal, image_goal in val_image_goals(episodes, scene_root):
        if lut_of is not sim:
            objects = sim.semantic_objects()
            lut = np.zeros(max(objects, default=0) + 1, np.int64)
            for object_id, obj in objects.items():
                if obj.category in GOAL_CATEGORIES:
                    lut[object_id] = GOAL_CATEGORIES.index(obj.category) + 1
            lut_of = sim
        ids = sim.renderer.render(goal_camera(image_goal), size, size, float(image_goal.hfov)).object_id  # [S, S]
        ids = np.asarray(ids, np.int64).ravel()
        known = (ids >= 0) & (ids < len(lut))
        area = np.bincount(lut[ids[known]], minlength=len(GOAL_CATEGORIES) + 1)[1:]  # pixels per category
        dominant.append(int(area.argmax()) if area.any() else -1)
        labels.append(GOAL_CATEGORIES.index(goal.object_category))
        shown.append(int((area > 0).sum()))
    return np.array(dominant), np.array(labels), np.array(shown)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--views", type=Path, nargs="+", required=True)
    parser.add_argument("--goal-images", type=Path, nargs="+", required=True)
    parser.add_argument("--episodes", type=Path, nargs="*", default=[], help="val content files, for --all-goals-cache")
    parser.add_argument("--scene-root", type=Path, default=REPO / "results/world/scene_datasets/synthetic_v1/val")
    parser.add_argument("--all-goals-cache", type=Path)
    parser.add_argument("--objects", type=float, nargs="+", default=[1.0], help="shares of each category's objects")
    parser.add_argument("--views-per-object", type=int, nargs="+", default=[80])
    parser.add_argument("--override", default="{}", help="JSON deep-merged over the classifier section")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--save-models", type=Path, help="folder to keep each trained model in")
    parser.add_argument("--dominant", action="store_true",
                        help="also score the rule 'the goal category covering most of the image' on every val image goal "
                             "(needs --episodes; the simulator's object ids, no training)")
    parser.add_argument("--only-dominant", action="store_true", help="--dominant, and train nothing")
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s", stream=sys.stderr)

    import torch

    torch.set_num_threads(args.threads)
    config = cfg.check(cfg.merge(cfg.load(cfg.DEFAULT_CONFIG_PATH), {"classifier": json.loads(args.override)}))
    params = classifier_params(config)
    views = load_view_set(args.views)
    goal_sets = [read_goal_images(p) for p in args.goal_images]
    goal_images = np.concatenate([g.images for g in goal_sets])
    goal_labels = np.array([GOAL_CATEGORIES.index(c) for g in goal_sets for c in g.category])
    extra = None
    if args.all_goals_cache:
        extra = all_val_goals(args.episodes, args.scene_root, args.all_goals_cache)
    if args.dominant or args.only_dominant:
        if not args.episodes:
            parser.error("--dominant needs --episodes (the val content files)")
        dominant, truth, shown = dominant_categories(args.episodes, args.scene_root)
        d = scores(truth, np.where(dominant < 0, (truth + 1) % len(GOAL_CATEGORIES), dominant))  # none shown: wrong
        print(f"rule 'the goal category covering most pixels', all {len(truth)} val image goals: accuracy {d.accuracy:.3f}, "
              f"balanced {d.balanced_accuracy:.3f}, per category {' '.join(f'{v:.2f}' for v in d.per_category)}; "
              f"{(shown > 1).mean():.2f} of the images show more than one goal category (mean {shown.mean():.2f})",
              flush=True)
        if args.only_dominant:
            return
    print(f"classifier {json.dumps(config['classifier'], sort_keys=True)}")
    print(f"val goal images {len(goal_labels)}" + (f", all val image goals {len(extra[1])}" if extra else ""))
    header = ("objects", "views/obj", "train objects", "train views", "epochs", "seconds", "val acc", "val bal",
              "val per category", "all acc", "all bal", "all per category")
    print("| " + " | ".join(header) + " |")
    for share in args.objects:
        for per_object in args.views_per_object:
            part = subset(views, share, per_object, seed=1)
            start = time.perf_counter()
            result = train_classifier(part, params, int(config["seed"]), progress=False)
            seconds = time.perf_counter() - start
            model, size = result.classifier.model, result.classifier.input_size
            s = scores(goal_labels, probabilities(model, goal_images, size).argmax(1))
            cells = [f"{share:g}", str(per_object), str(sum(part.objects_per_category().values())), str(len(part)),
                     str(len(result.history)), f"{seconds:.0f}", f"{s.accuracy:.3f}", f"{s.balanced_accuracy:.3f}",
                     " ".join(f"{v:.2f}" for v in s.per_category)]
            if args.save_models:
                from steps.classifier.predict import save_model

                save_model(args.save_models / f"objects{share:g}_views{per_object}.pt", result.classifier)
            print(f"val confusion (rows true {GOAL_CATEGORIES}):\n{s.confusion}", file=sys.stderr)
            if extra:
                e = scores(extra[1], probabilities(model, extra[0], size).argmax(1))
                print(f"all val image goals confusion:\n{e.confusion}", file=sys.stderr)
                cells += [f"{e.accuracy:.3f}", f"{e.balanced_accuracy:.3f}", " ".join(f"{v:.2f}" for v in e.per_category)]
            else:
                cells += ["", "", ""]
            print("| " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
