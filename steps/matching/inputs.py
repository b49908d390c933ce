"""What the matching stage reads besides its own feature stores.

- ``renders.h5`` (``steps.renders``, docs/renders.md): the instance of every render
  (``steps.renders.read_renders(images=False)``) and, for feature extraction and the figure, its
  ``/renders/rgb`` uint8 [R, H, W, 3], read one image at a time.
- ``goal_images.h5`` (``steps.goals``, docs/formats.md): the goal table and the episodes
  (``steps.goals.read_goal_images(images=False)``) and its ``/images`` uint8 [G, H, W, 3], one at a time.
- ``goal_predictions.csv`` (the classifier): scene, goal_index, goal_object_id, goal_image_id,
  predicted_category, p_<category>...
- the oracle table (evaluation only): a CSV with ``goal_object_id`` and ``instance`` (the true
  instance, -1 when none), optionally ``scene``.

Every error names the file (and the dataset or column).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import h5py
import numpy as np
import pandas as pd

from ..datasets.goal_images import GoalImagesFileError, read_goal_images
from ..renders import RendersFileError, read_renders

RENDER_RGB = "renders/rgb"
GOAL_IMAGES = "images"


class MatchingInputError(ValueError):
    """An input file of the matching stage that is missing or malformed; names the file."""


def _open(path: Path) -> h5py.File:
    path = Path(path)
    if not path.is_file():
        raise MatchingInputError(f"{path}: file does not exist")
    try:
        return h5py.File(path, "r")
    except OSError as error:
        raise MatchingInputError(f"{path}: not a readable HDF5 file: {error}") from error


class ImageStack:
    """Lazy ``uint8 [N, H, W, 3]`` images of one HDF5 dataset: ``len(s)``, ``s[i]`` -> [H, W, 3]."""

    def __init__(self, path: Path | str, dataset: str):
        self.path = Path(path)
        self.dataset_name = dataset
        self.file = _open(self.path)
        if dataset not in self.file:
            self.file.close()
            raise MatchingInputError(f"{self.path}: dataset '{dataset}' is missing")
        self.data = self.file[dataset]
        if self.data.ndim != 4 or self.data.shape[-1] != 3 or self.data.dtype != np.uint8:
            shape, dtype = self.data.shape, self.data.dtype
            self.file.close()
            raise MatchingInputError(f"{self.path}: dataset '{dataset}' must be uint8 [N, H, W, 3], "
                                     f"is {dtype} {list(shape)}")

    def __len__(self) -> int:
        return int(self.data.shape[0])

    def __getitem__(self, index: int) -> np.ndarray:
        return np.asarray(self.data[index])

    def close(self) -> None:
        self.file.close()

    def __enter__(self) -> ImageStack:  # noqa: PYI034 - the project writes the class name (steps.explore.store)
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def image_stack(path: Path | str, kind: str) -> ImageStack:
    """The images of a ``renders.h5`` (``kind="renders"``) or ``goal_images.h5`` (``kind="goals"``),
    after the file's own reader has checked its format."""
    if kind == "renders":
        read_render_instances(path)
        return ImageStack(path, RENDER_RGB)
    if kind == "goals":
        read_goal_set(path)
        return ImageStack(path, GOAL_IMAGES)
    raise ValueError(f"unknown image set kind {kind!r} (renders or goals)")


def read_render_object_masks(path: Path | str, dilate: int) -> np.ndarray:
    """bool [R, H, W]: every render's object mask (``/renders/object_mask``), grown by ``dilate`` px."""
    try:
        masks = np.asarray(read_renders(path, images=("object_mask",)).object_mask, bool)
    except RendersFileError as error:
        raise MatchingInputError(str(error)) from error
    if dilate > 0:
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * dilate + 1, 2 * dilate + 1))
        masks = np.stack([cv2.dilate(m.astype(np.uint8), kernel).astype(bool) for m in masks]) if len(masks) else masks
    return masks


def read_goal_thumbnails(path: Path | str, size: int) -> np.ndarray:
    """float32 [G, size, size, 3] in [0, 1]: every goal image resized (area) to ``size`` px square."""
    with image_stack(path, "goals") as stack:
        return np.stack([cv2.resize(stack[g], (size, size), interpolation=cv2.INTER_AREA).astype(np.float32) / 255.0
                         for g in range(len(stack))]) if len(stack) else np.zeros((0, size, size, 3), np.float32)


def read_render_geometry(path: Path | str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(float32 [R, H, W] depth in metres, float64 [R, 4, 4] habitat c2w, float64 [3, 3] intrinsics) of
    every render of a renders file."""
    try:
        renders = read_renders(path, images=("depth",))
    except RendersFileError as error:
        raise MatchingInputError(str(error)) from error
    return np.asarray(renders.depth, np.float32), np.asarray(renders.c2w, np.float64), np.asarray(renders.intrinsics,
                                                                                                    np.float64)


def read_render_instances(path: Path | str) -> np.ndarray:
    """int64 [R]: the instance id of every render of a renders file."""
    try:
        return np.asarray(read_renders(path, images=False).instance, np.int64)
    except RendersFileError as error:
        raise MatchingInputError(str(error)) from error


@dataclass
class GoalSet:
    """The goal images' table and the episodes that use them (images not loaded)."""

    goal_object_id: list[str]  # [G]
    goal_image_id: np.ndarray  # int64 [G]
    episode_id: list[str]  # [E]
    goal_index: np.ndarray  # int64 [E], row of the goal image of each episode
    image_count: int  # G
    scene: str | None  # the file's scene
    hfov: np.ndarray  # float64 [G], degrees: the goal cameras' horizontal field of view


def read_goal_set(path: Path | str) -> GoalSet:
    try:
        goals = read_goal_images(path, images=False)
    except GoalImagesFileError as error:
        raise MatchingInputError(str(error)) from error
    return GoalSet(list(goals.goal_object_id), np.asarray(goals.goal_image_id, np.int64), list(goals.episode_ids),
                   np.asarray(goals.episode_goal_index, np.int64), len(goals), goals.scene or None,
                   np.asarray(goals.hfov, np.float64))


@dataclass
class GoalPrediction:
    category: str  # the predicted category
    probabilities: dict[str, float]  # p_<category> columns, category -> probability


def read_predictions(path: Path | str, scene: str | None) -> dict[int, GoalPrediction]:
    """``goal_index -> GoalPrediction`` from a ``goal_predictions.csv`` (rows of ``scene`` only, when the
    file has a scene column and ``scene`` is given)."""
    path = Path(path)
    if not path.is_file():
        raise MatchingInputError(f"{path}: predictions file does not exist")
    table = pd.read_csv(path, dtype={"scene": str, "goal_object_id": str, "predicted_category": str})
    for column in ("goal_index", "predicted_category"):
        if column not in table.columns:
            raise MatchingInputError(f"{path}: column '{column}' is missing")
    if scene is not None and "scene" in table.columns:
        table = table[table["scene"] == scene]
    prob_columns = [c for c in table.columns if c.startswith("p_")]
    out: dict[int, GoalPrediction] = {}
    for row in table.itertuples(index=False):
        record = row._asdict()
        index = int(record["goal_index"])
        if index in out:
            raise MatchingInputError(f"{path}: goal_index {index} appears twice")
        out[index] = GoalPrediction(str(record["predicted_category"]),
                                    {c[2:]: float(record[c]) for c in prob_columns})
    return out


def read_oracle_table(path: Path | str, scene: str | None) -> dict[str, int]:
    """Evaluation only: ``goal_object_id -> true instance`` (-1: the object has no instance).

    Either a table with ``goal_object_id`` and ``instance`` columns, or the instances stage's
    ``instances_truth.csv`` (``instance``, ``object_id``: each instance's dominant true object, and
    optionally ``correct``, ``share``, ``voting_members``), inverted: an object's true instance is
    among those whose dominant object it is, correct ones first, then the most members on it
    (share x voting_members), then the lowest id. Rows of other scenes are dropped when the
    table has a ``scene`` column."""
    path = Path(path)
    if not path.is_file():
        raise MatchingInputError(f"{path}: oracle table does not exist")
    table = pd.read_csv(path, dtype={"scene": str, "goal_object_id": str, "object_id": str})
    if scene is not None and "scene" in table.columns:
        table = table[table["scene"] == scene]
    if "goal_object_id" in table.columns and "instance" in table.columns:
        out: dict[str, int] = {}
        for object_id, instance in zip(table["goal_object_id"], table["instance"]):
            if object_id in out and out[object_id] != int(instance):
                raise MatchingInputError(f"{path}: goal_object_id {object_id} maps to two instances")
            out[str(object_id)] = int(instance)
        return out
    if "object_id" not in table.columns or "instance" not in table.columns:
        raise MatchingInputError(f"{path}: an oracle table needs columns goal_object_id + instance, or "
                                 "instance + object_id (instances_truth.csv)")
    best: dict[str, tuple] = {}
    for record in table.to_dict("records"):
        object_id, instance = str(record["object_id"]), int(record["instance"])
        if object_id in ("-1", "nan"):
            continue
        members = float(record.get("share", 1.0)) * float(record.get("voting_members", 1.0))
        key = (-int(record.get("correct", 1)), -members, instance)
        if object_id not in best or key < best[object_id]:
            best[object_id] = key
    return {object_id: key[2] for object_id, key in best.items()}
