"""Training: class-balanced epochs of augmented views, AdamW with cosine decay, early stopping on
the held-out objects' balanced accuracy; the best epoch's weights are kept."""

from __future__ import annotations

import contextlib
import copy
import logging
import math
import time
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from ..datasets.iin import GOAL_CATEGORIES
from ..params import as_dict
from .augment import augmented_inputs
from .data import ViewSet, balanced_epoch, cap_views_per_object, split_by_object
from .metrics import scores
from .model import build_model
from .params import ClassifierParams
from .predict import TrainedClassifier, probabilities

log = logging.getLogger("steps.classifier")

HISTORY_COLUMNS = ("epoch", "lr", "train_loss", "train_accuracy", "holdout_loss", "holdout_accuracy",
                   "holdout_balanced_accuracy", "seconds", "best")


@contextlib.contextmanager
def deterministic(seed: int, device: torch.device) -> Iterator[None]:
    """Seed torch and switch on its deterministic algorithms for the block (restored after)."""
    enabled = torch.are_deterministic_algorithms_enabled()
    warn_only = torch.is_deterministic_algorithms_warn_only_enabled()
    torch.manual_seed(seed)
    # CUDA has ops without a deterministic kernel: warn there instead of failing.
    torch.use_deterministic_algorithms(True, warn_only=device.type == "cuda")
    try:
        yield
    finally:
        torch.use_deterministic_algorithms(enabled, warn_only=warn_only)


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise ValueError("classifier.train.device is 'cuda' but torch sees no CUDA device")
    return torch.device(name)


@dataclass
class TrainResult:
    classifier: TrainedClassifier
    history: list[dict]
    best_epoch: int  # 1-based; 0 = no epoch ran
    train_rows: np.ndarray  # int [T]
    holdout_rows: np.ndarray  # int [H], the scored held-out views


def _holdout_scores(model: nn.Module, views: ViewSet, rows: np.ndarray, input_size: int, device: torch.device,
                    batch_size: int) -> tuple[float, float, float]:
    """(loss, accuracy, balanced accuracy) of ``model`` on the held-out ``rows`` (no augmentation)."""
    probs = probabilities(model, views.images[rows], input_size, device, batch_size)  # [H, C]
    true = views.labels[rows]
    loss = float(-np.mean(np.log(np.maximum(probs[np.arange(len(rows)), true], 1e-12))))
    s = scores(true, probs.argmax(axis=1))
    return loss, s.accuracy, s.balanced_accuracy


def train_classifier(views: ViewSet, params: ClassifierParams, master_seed: int, progress: bool = True
                     ) -> TrainResult:
    """Train the configured network on ``views``; deterministic for (views, params, seed, threads)."""
    train_p, model_p = params.train, params.model
    seed = master_seed + train_p.seed
    device = resolve_device(train_p.device)
    split_rng, epoch_rng, augment_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3))
    train_rows, holdout_rows = split_by_object(views, train_p.holdout_share, split_rng)
    holdout_rows = cap_views_per_object(views, holdout_rows, train_p.holdout_views_per_object)
    missing = [c for c, n in views.objects_per_category(train_rows).items() if n == 0]
    if len(missing) == len(GOAL_CATEGORIES):
        raise ValueError(f"no training views at all (views files: {views.sources})")
    if missing:
        log.warning("no training views of categories %s: the classifier will never predict them", missing)
    log.info("training objects %s (%d views), held-out objects %s (%d views scored)",
             views.objects_per_category(train_rows), len(train_rows), views.objects_per_category(holdout_rows),
             len(holdout_rows))
    steps_per_epoch = math.ceil(train_p.images_per_epoch / train_p.batch_size)
    total_steps = steps_per_epoch * train_p.epochs
    history: list[dict] = []
    with deterministic(seed, device):
        # channels_last: about 15% faster convolutions on the CPU (oneDNN), same results on re-runs.
        model = build_model(model_p, len(GOAL_CATEGORIES)).to(device, memory_format=torch.channels_last)
        optimiser = torch.optim.AdamW(model.parameters(), lr=train_p.lr, weight_decay=train_p.weight_decay)
        schedule = torch.optim.lr_scheduler.LambdaLR(
            optimiser, lambda step: 0.5 * (1.0 + math.cos(math.pi * min(step, total_steps) / total_steps)))
        criterion = nn.CrossEntropyLoss(label_smoothing=train_p.label_smoothing)
        best_state, best_key, best_epoch, stale = None, None, 0, 0
        for epoch in range(1, train_p.epochs + 1):
            start = time.perf_counter()
            lr = optimiser.param_groups[0]["lr"]
            order = balanced_epoch(views.labels, train_rows, train_p.images_per_epoch, epoch_rng)
            model.train()
            loss_sum, correct, seen = 0.0, 0, 0
            batches = range(0, len(order), train_p.batch_size)
            for b in tqdm(batches, desc=f"epoch {epoch}/{train_p.epochs}", unit="batch", leave=False,
                          disable=not progress):
                rows = order[b : b + train_p.batch_size]
                if len(rows) < 2:  # batch norm needs two images
                    continue
                x = augmented_inputs(views.images[rows], model_p.input_size, params.augment, augment_rng)
                x = x.to(device, memory_format=torch.channels_last)  # [B, 3, s, s]
                y = torch.from_numpy(views.labels[rows]).to(device)
                logits = model(x)  # [B, C]
                loss = criterion(logits, y)
                optimiser.zero_grad(set_to_none=True)
                loss.backward()
                optimiser.step()
                schedule.step()
                loss_sum += float(loss.detach()) * len(rows)
                correct += int((logits.argmax(dim=1) == y).sum())
                seen += len(rows)
            row = {"epoch": epoch, "lr": lr, "train_loss": loss_sum / max(seen, 1),
                   "train_accuracy": correct / max(seen, 1)}
            if len(holdout_rows):
                h_loss, h_acc, h_bal = _holdout_scores(model, views, holdout_rows, model_p.input_size, device,
                                                       2 * train_p.batch_size)
                key = (h_bal, -h_loss)
            else:  # nothing held out: the last epoch is the best
                h_loss = h_acc = h_bal = float("nan")
                key = (epoch, 0.0)
            improved = best_key is None or key > best_key
            if improved:
                best_state, best_key, best_epoch, stale = copy.deepcopy(model.state_dict()), key, epoch, 0
            else:
                stale += 1
            row.update(holdout_loss=h_loss, holdout_accuracy=h_acc, holdout_balanced_accuracy=h_bal,
                       seconds=time.perf_counter() - start, best=int(improved))
            history.append(row)
            log.info("epoch %d: lr %.2e, train loss %.3f acc %.3f, held-out loss %.3f acc %.3f balanced %.3f, %.1f s%s",
                     epoch, lr, row["train_loss"], row["train_accuracy"], h_loss, h_acc, h_bal, row["seconds"],
                     " (best)" if improved else "")
            if stale >= train_p.patience:
                log.info("early stop after epoch %d: no better held-out balanced accuracy for %d epochs",
                         epoch, stale)
                break
        if best_state is not None:
            model.load_state_dict(best_state)
    model = model.cpu().eval()
    keys = np.array(views.object_keys, dtype=object)
    info = {
        "params": as_dict(params), "seed": seed, "best_epoch": best_epoch, "history": history,
        "train_objects": sorted(set(keys[train_rows])), "holdout_objects": sorted(set(keys[holdout_rows])),
        "train_views": int(len(train_rows)), "sources": list(views.sources),
        "objects_per_category": views.objects_per_category(),  # every object with views, held-out ones too: the prior
    }
    classifier = TrainedClassifier(model, model_p.arch, model_p.input_size, GOAL_CATEGORIES, info)
    return TrainResult(classifier, history, best_epoch, train_rows, holdout_rows)
