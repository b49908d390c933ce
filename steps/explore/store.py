"""The observation store: one HDF5 file per scene (floor) of the frames the explorer kept.

Layout (docs/formats.md, "Observation store"):

    /frames/rgb        uint8   [N, H, W, 3]   colour
    /frames/depth      float32 [N, H, W]      planar camera z, metres (clipped to the sensor range)
    /frames/semantic   int32   [N, H, W]      instance ids of the simulator's sensor (labels and
                                              oracle ablations only; never used by the method)
    /frames/c2w        float64 [N, 4, 4]      camera-to-world, habitat camera (+y up, looks -z)
    /frames/step       int32   [N]            the exploration step the frame was taken at
    /intrinsics        float64 [3, 3]         pinhole K of every frame (pixels, origin top-left)
    /semantic_objects/id           int32   [K]     the semantic sensor's ids of the scene's objects
    /semantic_objects/category     str     [K]     their annotated categories (the id -> category
                                                   table a semantic sensor comes with)
    /semantic_objects/aabb_center  float64 [K, 3]  evaluation only: their true boxes (world, metres)
    /semantic_objects/aabb_size    float64 [K, 3]
    attributes: format, format_version, scene, split, width, height, hfov_deg, depth_units,
                depth_min, depth_max, pose_convention, quaternion_order, floor_height, config
                (JSON of the stage config), frame_count, complete (True once closed)

Frames are appended as they come, chunked one frame per chunk and gzip-compressed. The writer
works on a temporary file beside the target and fsyncs and renames it on
:meth:`ObservationWriter.close`, so a killed run leaves no file that looks complete; the reader
refuses files without ``complete``.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from ..atomic import fsync_path, temporary_name

FORMAT = "gaussnav-observations"
FORMAT_VERSION = 2  # 2: /semantic_objects


class ObservationFileError(ValueError):
    """An observation file that is missing, truncated, incomplete or malformed; names the file."""


@dataclass
class Frame:
    rgb: np.ndarray  # uint8 [H, W, 3]
    depth: np.ndarray  # float32 [H, W], metres
    semantic: np.ndarray  # int32 [H, W]
    c2w: np.ndarray  # float64 [4, 4]
    step: int


class ObservationWriter:
    """``with ObservationWriter(path, ...) as w: w.append(frame)``; renames into place on success."""

    def __init__(self, path: Path, width: int, height: int, hfov_deg: float, intrinsics: np.ndarray, attributes: dict,
                 compression_level: int = 4):
        self.path = Path(path)
        self.tmp = temporary_name(self.path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.file = h5py.File(self.tmp, "w")
        self.count = 0
        f = self.file
        f.attrs["format"] = FORMAT
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["width"] = width
        f.attrs["height"] = height
        f.attrs["hfov_deg"] = hfov_deg
        f.attrs["depth_units"] = "metres (planar camera z)"
        f.attrs["pose_convention"] = "camera-to-world, habitat camera: +x right, +y up, looks along -z; world +y up"
        f.attrs["quaternion_order"] = "xyzw"
        f.attrs["complete"] = False
        for key, value in attributes.items():
            f.attrs[key] = json.dumps(value) if isinstance(value, (dict, list)) else value
        f.create_dataset("intrinsics", data=np.asarray(intrinsics, np.float64))
        frames = f.create_group("frames")
        opts = dict(compression="gzip", compression_opts=compression_level, shuffle=True)
        frames.create_dataset("rgb", (0, height, width, 3), np.uint8, maxshape=(None, height, width, 3), chunks=(1, height, width, 3), **opts)
        frames.create_dataset("depth", (0, height, width), np.float32, maxshape=(None, height, width), chunks=(1, height, width), **opts)
        frames.create_dataset("semantic", (0, height, width), np.int32, maxshape=(None, height, width), chunks=(1, height, width), **opts)
        frames.create_dataset("c2w", (0, 4, 4), np.float64, maxshape=(None, 4, 4), chunks=(256, 4, 4))
        frames.create_dataset("step", (0,), np.int32, maxshape=(None,), chunks=(1024,))

    def append(self, frame: Frame) -> None:
        frames = self.file["frames"]
        n = self.count
        for name, value in (("rgb", frame.rgb), ("depth", frame.depth), ("semantic", frame.semantic), ("c2w", frame.c2w)):
            frames[name].resize(n + 1, axis=0)
            frames[name][n] = value
        frames["step"].resize(n + 1, axis=0)
        frames["step"][n] = frame.step
        self.count += 1

    def set_semantic_objects(self, objects: dict) -> None:
        """Store the scene's id -> category table (``Simulator.semantic_objects()``: id ->
        :class:`steps.sim.interface.SemanticObject`) and, for evaluation only, the objects' boxes."""
        ids = sorted(objects)
        group = self.file.require_group("semantic_objects")
        group.create_dataset("id", data=np.asarray(ids, np.int32))
        group.create_dataset("category", data=[objects[i].category for i in ids], dtype=h5py.string_dtype())
        group.create_dataset("aabb_center", data=np.asarray([objects[i].center for i in ids], np.float64).reshape(-1, 3))
        group.create_dataset("aabb_size", data=np.asarray([objects[i].size for i in ids], np.float64).reshape(-1, 3))

    def close(self) -> None:
        """Mark the file complete, fsync it and move it into place."""
        if "semantic_objects" not in self.file:
            raise ObservationFileError(f"{self.path}: no semantic object table was stored (set_semantic_objects)")
        self.file.attrs["frame_count"] = self.count
        self.file.attrs["complete"] = True
        self.file.flush()
        self.file.close()
        fsync_path(self.tmp)
        os.replace(self.tmp, self.path)

    def abort(self) -> None:
        """Close and delete the temporary file (after a failure)."""
        try:
            self.file.close()
        finally:
            self.tmp.unlink(missing_ok=True)

    def __enter__(self) -> "ObservationWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


class ObservationReader:
    """Lazy access to a complete observation file: ``len(r)``, ``r[i]`` -> :class:`Frame`, ``r.c2w``."""

    REQUIRED = ("frames/rgb", "frames/depth", "frames/semantic", "frames/c2w", "frames/step", "intrinsics")

    def __init__(self, path: Path):
        self.path = Path(path)
        if not self.path.exists():
            raise ObservationFileError(f"{self.path}: observation file does not exist")
        try:
            self.file = h5py.File(self.path, "r")
        except OSError as error:
            raise ObservationFileError(f"{self.path}: not a readable HDF5 file (truncated or corrupt?): {error}") from error
        attrs = self.file.attrs
        if attrs.get("format") != FORMAT:
            self.file.close()
            raise ObservationFileError(f"{self.path}: attribute 'format' is {attrs.get('format')!r}, expected {FORMAT!r}")
        if not bool(attrs.get("complete", False)):
            self.file.close()
            raise ObservationFileError(f"{self.path}: incomplete observation file (the writer did not finish)")
        for key in self.REQUIRED:
            if key not in self.file:
                self.file.close()
                raise ObservationFileError(f"{self.path}: dataset '{key}' is missing")
        n = int(attrs.get("frame_count", -1))
        lengths = {key: self.file[key].shape[0] for key in self.REQUIRED if key.startswith("frames/")}
        if any(length != n for length in lengths.values()):
            self.file.close()
            raise ObservationFileError(f"{self.path}: frame_count {n} disagrees with dataset lengths {lengths}")
        self.width = int(attrs["width"])
        self.height = int(attrs["height"])
        self.hfov = float(attrs["hfov_deg"])
        self.intrinsics = np.asarray(self.file["intrinsics"][...])
        self.c2w = np.asarray(self.file["frames/c2w"][...])  # [N, 4, 4], small: read eagerly
        self.steps = np.asarray(self.file["frames/step"][...])

    def semantic_categories(self) -> dict[int, str]:
        """The semantic sensor's id -> category table of the scene (what a semantic sensor comes with)."""
        if "semantic_objects" not in self.file:
            raise ObservationFileError(f"{self.path}: group 'semantic_objects' is missing (format_version "
                                       f"{self.file.attrs.get('format_version')}; rerun the exploration)")
        group = self.file["semantic_objects"]
        return {int(i): c.decode() if isinstance(c, bytes) else str(c)
                for i, c in zip(group["id"][...], group["category"][...])}

    def true_object_boxes(self) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        """Evaluation only: id -> (AABB centre [3], size [3]) of the scene's objects, metres."""
        self.semantic_categories()  # the same check
        group = self.file["semantic_objects"]
        return {int(i): (c, s) for i, c, s in zip(group["id"][...], group["aabb_center"][...], group["aabb_size"][...])}

    def attribute(self, key: str):
        value = self.file.attrs[key]
        if isinstance(value, str) and value[:1] in "{[":
            return json.loads(value)
        return value

    def __len__(self) -> int:
        return int(self.c2w.shape[0])

    def __getitem__(self, index: int) -> Frame:
        if not -len(self) <= index < len(self):
            raise IndexError(f"{self.path}: frame {index} of {len(self)}")
        f = self.file["frames"]
        try:
            return Frame(f["rgb"][index], f["depth"][index], f["semantic"][index], self.c2w[index], int(self.steps[index]))
        except OSError as error:
            raise ObservationFileError(f"{self.path}: frame {index} cannot be read (corrupt?): {error}") from error

    def __iter__(self):
        for i in range(len(self)):
            yield self[i]

    def close(self) -> None:
        self.file.close()

    def __enter__(self) -> "ObservationReader":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
