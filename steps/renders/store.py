"""``renders.h5``: the per-instance renders of one scene and map variant (docs/renders.md).

Layout (R renders of H x W pixels):

    /renders/rgb            uint8   [R, H, W, 3]  colour (black where the map has nothing)
    /renders/depth          float32 [R, H, W]     metres, camera z: composited depth / silhouette where
                                                  the silhouette >= 0.5, 0 elsewhere
    /renders/silhouette     float16 [R, H, W]     composited opacity in [0, 1]
    /renders/object_mask    uint8   [R, H, W]     1 where the instance's members' weight >= object_min_weight
    /renders/instance       int32   [R]           instance id of instances.h5
    /renders/category       str     [R]           the instance's category
    /renders/view_rank      int32   [R]           rank of the training view (0 = best); -1 object-centred
    /renders/base           int32   [R]           row of the base render (theta 0) this one augments
    /renders/source_frame   int64   [R]           observation-store frame of the training view; -1 object-centred
    /renders/direction      str     [R]           "none" | "orbit" (base views) | "horizontal" | "vertical"
    /renders/theta_deg      float64 [R]           degrees, the NVS angle (0 for base views)
    /renders/c2w            float64 [R, 4, 4]     habitat camera-to-world (+y up, looks along -z)
    /renders/distance       float64 [R]           metres, camera centre to the instance centroid
    /renders/object_pixels  int64   [R]           pixels of object_mask
    /renders/camera_free    uint8   [R]           1 when the camera centre is in explored free space (base views: 1)
    /intrinsics             float64 [3, 3]        pinhole K of every render (pixels, origin top-left)
    attributes: format, format_version, scene, split, width, height, hfov_deg, rgb_source ("map" |
                "simulator"), background, coordinate_frame, render_count, instance_count, params
                (JSON), config (JSON), inputs (JSON), seconds (JSON)

Written through :func:`steps.atomic.atomic_path`; :func:`read_renders` names the file in every error.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from ..atomic import atomic_path

FORMAT = "gaussnav-renders"
FORMAT_VERSION = 1
COORDINATE_FRAME = "habitat world: metres, +y up; c2w are habitat cameras (+y up, looking along -z)"
BACKGROUND = "black: pixels the map does not cover render colour 0, silhouette 0, depth 0"

IMAGE_FIELDS = ("rgb", "depth", "silhouette", "object_mask")
ROW_FIELDS = ("instance", "category", "view_rank", "base", "source_frame", "direction", "theta_deg", "c2w",
              "distance", "object_pixels", "camera_free")
STRING_FIELDS = ("category", "direction")
DTYPES = {"rgb": np.uint8, "depth": np.float32, "silhouette": np.float16, "object_mask": np.uint8,
          "instance": np.int32, "view_rank": np.int32, "base": np.int32, "source_frame": np.int64,
          "theta_deg": np.float64, "c2w": np.float64, "distance": np.float64, "object_pixels": np.int64,
          "camera_free": np.uint8}


class RendersFileError(ValueError):
    """A renders file that is missing, of another format or inconsistent; names the file."""


@dataclass
class RenderSet:
    """Every render of a scene, row-aligned arrays (see the module docstring for shapes and units)."""

    rgb: np.ndarray  # uint8 [R, H, W, 3]
    depth: np.ndarray  # float32 [R, H, W]
    silhouette: np.ndarray  # float16 [R, H, W]
    object_mask: np.ndarray  # uint8 [R, H, W]
    instance: np.ndarray  # int32 [R]
    category: list[str]  # [R]
    view_rank: np.ndarray  # int32 [R]
    base: np.ndarray  # int32 [R]
    source_frame: np.ndarray  # int64 [R]
    direction: list[str]  # [R]
    theta_deg: np.ndarray  # float64 [R]
    c2w: np.ndarray  # float64 [R, 4, 4]
    distance: np.ndarray  # float64 [R]
    object_pixels: np.ndarray  # int64 [R]
    camera_free: np.ndarray  # uint8 [R]
    intrinsics: np.ndarray  # float64 [3, 3]
    attrs: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.instance.shape[0])

    @property
    def width(self) -> int:
        return int(self.rgb.shape[2])

    @property
    def height(self) -> int:
        return int(self.rgb.shape[1])

    def rows_of(self, instance_id: int) -> np.ndarray:
        """int64 [k]: the rows of one instance, in file order."""
        return np.flatnonzero(self.instance == instance_id)


def check_rows(renders: RenderSet, where: str = "renders") -> None:
    """Raise ValueError unless every field has R rows and the images agree in size."""
    n = len(renders)
    for name in IMAGE_FIELDS + ROW_FIELDS:
        value = getattr(renders, name)
        if len(value) != n:
            raise ValueError(f"{where}: field '{name}' has {len(value)} rows, expected {n}")
    shapes = {getattr(renders, name).shape[1:3] for name in IMAGE_FIELDS}
    if len(shapes) != 1:
        raise ValueError(f"{where}: image fields disagree in size: {shapes}")
    if renders.c2w.shape[1:] != (4, 4) or renders.intrinsics.shape != (3, 3):
        raise ValueError(f"{where}: c2w must be [R, 4, 4] and intrinsics [3, 3]")


def write_renders(path: Path | str, renders: RenderSet, attrs: dict) -> None:
    check_rows(renders, str(path))
    n, h, w = len(renders), renders.height, renders.width
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["format"] = FORMAT
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["coordinate_frame"] = COORDINATE_FRAME
        f.attrs["background"] = BACKGROUND
        f.attrs["render_count"] = n
        f.attrs["width"] = w
        f.attrs["height"] = h
        for key, value in attrs.items():
            f.attrs[key] = json.dumps(value) if isinstance(value, (dict, list, tuple)) else value
        g = f.create_group("renders")
        for name in IMAGE_FIELDS:
            data = np.asarray(getattr(renders, name), DTYPES[name])
            chunks = (1, *data.shape[1:]) if n else None
            g.create_dataset(name, data=data, chunks=chunks, compression="gzip", compression_opts=1, shuffle=True)
        for name in ROW_FIELDS:
            if name in STRING_FIELDS:
                g.create_dataset(name, data=np.array(getattr(renders, name), dtype=object).reshape(n),
                                 dtype=h5py.string_dtype())
            else:
                g.create_dataset(name, data=np.asarray(getattr(renders, name), DTYPES[name]))
        f.create_dataset("intrinsics", data=np.asarray(renders.intrinsics, np.float64))


REQUIRED = tuple(f"renders/{name}" for name in IMAGE_FIELDS + ROW_FIELDS) + ("intrinsics",)


def read_renders(path: Path | str, images: bool | tuple[str, ...] = True) -> RenderSet:
    """Read a renders file; ``images=False`` skips the image datasets (empty [0, H, W] arrays then,
    R rows of everything else), a tuple of ``IMAGE_FIELDS`` names reads only those. Every error
    names the file."""
    wanted = IMAGE_FIELDS if images is True else () if images is False else tuple(images)
    unknown = sorted(set(wanted) - set(IMAGE_FIELDS))
    if unknown:
        raise ValueError(f"read_renders: unknown image fields {unknown} (known: {list(IMAGE_FIELDS)})")
    path = Path(path)
    if not path.is_file():
        raise RendersFileError(f"{path}: renders file does not exist")
    try:
        f = h5py.File(path, "r")
    except OSError as error:
        raise RendersFileError(f"{path}: not a readable HDF5 file: {error}") from error
    with f:
        if f.attrs.get("format") != FORMAT:
            raise RendersFileError(f"{path}: attribute 'format' is {f.attrs.get('format')!r}, expected {FORMAT!r}")
        if int(f.attrs.get("format_version", -1)) != FORMAT_VERSION:
            raise RendersFileError(f"{path}: format_version {f.attrs.get('format_version')} "
                                   f"(this code reads {FORMAT_VERSION})")
        missing = [k for k in REQUIRED if k not in f]
        if missing:
            raise RendersFileError(f"{path}: datasets {missing} are missing")
        try:
            data = {}
            for name in IMAGE_FIELDS:
                ds = f[f"renders/{name}"]
                data[name] = ds[...] if name in wanted else np.zeros((0, *ds.shape[1:]), ds.dtype)
            for name in ROW_FIELDS:
                value = f[f"renders/{name}"][...]
                if name in STRING_FIELDS:
                    value = [v.decode() if isinstance(v, bytes) else str(v) for v in value]
                data[name] = value
            k = f["intrinsics"][...]
        except OSError as error:
            raise RendersFileError(f"{path}: a dataset cannot be read (corrupt?): {error}") from error
        attrs = {}
        for key, value in f.attrs.items():
            if isinstance(value, str) and value[:1] in "{[":
                value = json.loads(value)
            attrs[key] = value.item() if isinstance(value, np.generic) else value
    renders = RenderSet(**data, intrinsics=k, attrs=attrs)
    n = len(renders)
    lengths = {name: len(data[name]) for name in ROW_FIELDS + wanted}
    if any(v != n for v in lengths.values()):
        raise RendersFileError(f"{path}: datasets disagree on the number of renders: {lengths}")
    if wanted == IMAGE_FIELDS:
        try:
            check_rows(renders, str(path))
        except ValueError as error:
            raise RendersFileError(str(error)) from error
    return renders
