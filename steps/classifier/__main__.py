"""The goal classifier stages: train on the train split's views, predict goal images, report.

    python -m steps.classifier train --views results/classifier/views/<SceneID>.h5 ... \\
        --out-model results/classifier/goal_classifier.pt --out-history results/classifier/training.csv \\
        [--config-json JSON | --configfile YAML... --variant NAME] [--classifier-json JSON] \\
        [--threads N] [--no-progress] [--log FILE]
    python -m steps.classifier predict --model results/classifier/goal_classifier.pt \\
        --goal-images results/val/<SceneID>/goal_images.h5 --out results/val/<SceneID>/<variant>/goal_predictions.csv \\
        [--config-json JSON | --configfile YAML...] [--threads N] [--log FILE]
    python -m steps.classifier report --predictions P.csv ... --goal-images G.h5 ... \\
        --out-csv classifier_accuracy.csv --out-png classifier_confusion.png [--title T] [--log FILE]

``train`` reads the ``seed`` and the ``classifier`` section (less ``classifier.data``, which the views
generator ``python -m steps.world goal-views`` reads); ``predict`` reads ``classifier.train.device`` and
``classifier.predict`` (the model file holds everything else prediction needs) and ``report`` no
config. ``report`` is evaluation only: the true categories come
from the goal-images files. Exit status 2 on bad inputs or config; nothing is written then.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .. import config as cfg
from ..cli import add_config_arguments, apply_overrides, resolve_config, setup_logging
from ..params import ParamsError


def _threads(n: int | None) -> None:
    import torch

    if n is not None:
        torch.set_num_threads(max(1, n))


def _cmd_train(args: argparse.Namespace) -> None:
    import pandas as pd

    from .data import load_view_set
    from .params import classifier_params
    from .predict import save_model
    from .report import write_csv
    from .train import HISTORY_COLUMNS, train_classifier

    log = setup_logging(args.log)
    config = apply_overrides(resolve_config(args), "classifier", args.classifier_json, "--classifier-json")
    params = classifier_params(config)
    _threads(args.threads)
    start = time.perf_counter()
    views = load_view_set(args.views)
    log.info("%d views of %s objects from %d files (%.1f s to load)", len(views), views.objects_per_category(),
             len(args.views), time.perf_counter() - start)
    result = train_classifier(views, params, int(config["seed"]), progress=not args.no_progress)
    seconds = time.perf_counter() - start
    result.classifier.info["seconds"] = round(seconds, 3)
    history = pd.DataFrame(result.history, columns=list(HISTORY_COLUMNS))
    write_csv(args.out_history, history)
    save_model(args.out_model, result.classifier)
    log.info("trained %s at %d px: best epoch %d of %d, %.1f s in all", params.model.arch, params.model.input_size,
             result.best_epoch, len(result.history), seconds)


def _cmd_predict(args: argparse.Namespace) -> None:
    from ..datasets.goal_images import read_goal_images
    from .predict import apply_prior, class_prior, load_model, probabilities
    from .report import prediction_table, write_csv

    from ..device import resolve_device

    log = setup_logging(args.log)
    _threads(args.threads)
    section = resolve_config(args).get("classifier", {})
    device_name = section.get("train", {}).get("device")
    if device_name is None:
        raise ParamsError("config key 'classifier.train.device' is missing (the predict step reads it and classifier.predict)")
    prior_kind = section.get("predict", {}).get("prior")
    if prior_kind is None:
        raise ParamsError("config key 'classifier.predict.prior' is missing (validate the config first: the schema fills it)")
    device = resolve_device(device_name, "classifier.train.device")
    classifier = load_model(args.model)
    prior = class_prior(classifier, prior_kind, args.model)  # [C]
    goals = read_goal_images(args.goal_images)
    probs = probabilities(classifier.model.to(device), goals.images, classifier.input_size, device)  # [G, C]
    probs = apply_prior(probs, prior)
    table = prediction_table(goals.scene, goals.goal_object_id, goals.goal_image_id, probs)
    write_csv(args.out, table)
    log.info("%s: %d goal images classified, predicted %s", goals.scene, len(table),
             table["predicted_category"].value_counts().to_dict())


def _cmd_report(args: argparse.Namespace) -> None:
    import pandas as pd

    from ..datasets.goal_images import read_goal_images
    from .report import confusion_figure, join_truth, read_predictions, report_table, write_csv

    log = setup_logging(args.log)
    truth = {}
    for path in args.goal_images:
        goals = read_goal_images(path, images=False)
        if goals.scene in truth:
            raise ValueError(f"{path}: a second goal-images file of scene {goals.scene}")
        truth[goals.scene] = (goals.goal_object_id, goals.category)
    predictions = pd.concat([read_predictions(p) for p in args.predictions], ignore_index=True)
    table, s = report_table(join_truth(predictions, truth))
    confusion_figure(args.out_png, s, args.title)
    write_csv(args.out_csv, table)
    log.info("accuracy %.3f, balanced %.3f over %d goal images; per category %s", s.accuracy, s.balanced_accuracy,
             int(s.confusion.sum()), dict(zip(table["category"][:6], table["accuracy"][:6].round(3))))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m steps.classifier", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("train", help="train the goal classifier on views files of the train split")
    p.add_argument("--views", type=Path, nargs="+", required=True, help="classifier_views.h5 files (one per scene)")
    p.add_argument("--out-model", type=Path, required=True)
    p.add_argument("--out-history", type=Path, required=True, help="per-epoch training CSV")
    p.add_argument("--classifier-json", help="overrides of the classifier section, as JSON")
    p.add_argument("--threads", type=int, help="torch threads (default: torch's)")
    p.add_argument("--no-progress", action="store_true")
    add_config_arguments(p)
    p.set_defaults(func=_cmd_train)
    p = sub.add_parser("predict", help="classify a scene's goal images")
    p.add_argument("--model", type=Path, required=True)
    p.add_argument("--goal-images", type=Path, required=True)
    p.add_argument("--out", type=Path, required=True, help="goal_predictions.csv to write")
    p.add_argument("--threads", type=int)
    add_config_arguments(p)
    p.set_defaults(func=_cmd_predict)
    p = sub.add_parser("report", help="evaluation only: accuracy per category against the goal images' categories")
    p.add_argument("--predictions", type=Path, nargs="+", required=True)
    p.add_argument("--goal-images", type=Path, nargs="+", required=True)
    p.add_argument("--out-csv", type=Path, required=True)
    p.add_argument("--out-png", type=Path, required=True)
    p.add_argument("--title", default="goal classifier on the goal images")
    p.add_argument("--log", type=Path)
    p.set_defaults(func=_cmd_report)
    args = parser.parse_args(argv)
    from ..datasets.goal_images import GoalImagesFileError
    from .model import WeightsFileError
    from .predict import ModelFileError
    from .views import ViewsFileError

    try:
        args.func(args)
    except (cfg.ConfigError, ParamsError, ViewsFileError, WeightsFileError, ModelFileError, GoalImagesFileError,
            ValueError, FileNotFoundError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
