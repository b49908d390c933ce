"""Export to the standard 3D Gaussian Splatting PLY layout (INRIA's ``point_cloud.ply``).

``binary_little_endian`` float32 vertices with the properties, in order:

    x y z                 mean (our world frame: habitat, +y up, metres)
    nx ny nz              0 (unused normals)
    f_dc_0 f_dc_1 f_dc_2  SH degree 0: (rgb - 0.5) / C0, C0 = 0.28209479177387814
    opacity               logit of the opacity (viewers apply a sigmoid)
    scale_0 scale_1 scale_2  log radius, repeated (isotropic; viewers apply exp)
    rot_0 rot_1 rot_2 rot_3  identity quaternion (w, x, y, z) = (1, 0, 0, 0)

No ``f_rest_*`` properties (SH degree 0), which splat viewers accept. Class labels are not in the
PLY (they are in the checkpoint); an optional ``label`` property can be appended for tools that
read it (``with_labels=True``), placed last so that viewers reading by name ignore it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..atomic import atomic_path

SH_C0 = 0.28209479177387814
PROPERTIES = ("x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2", "opacity",
              "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3")


@dataclass
class PlyGaussians:
    means: np.ndarray  # [N, 3]
    colours: np.ndarray  # [N, 3] rgb = 0.5 + C0 f_dc
    logit_opacities: np.ndarray  # [N]
    log_scales: np.ndarray  # [N, 3]
    rotations: np.ndarray  # [N, 4] (w, x, y, z)
    labels: np.ndarray | None  # [N] or None


def write_ply(path: Path, means: np.ndarray, log_radii: np.ndarray, logit_opacities: np.ndarray,
              colours: np.ndarray, labels: np.ndarray | None = None) -> None:
    n = means.shape[0]
    dtype = [(p, "<f4") for p in PROPERTIES] + ([("label", "u1")] if labels is not None else [])
    v = np.zeros(n, dtype=dtype)
    v["x"], v["y"], v["z"] = (np.asarray(means[:, i], np.float32) for i in range(3))
    for i in range(3):
        v[f"f_dc_{i}"] = (np.asarray(colours[:, i], np.float64) - 0.5) / SH_C0
        v[f"scale_{i}"] = np.asarray(log_radii, np.float32).reshape(n)
    v["opacity"] = np.asarray(logit_opacities, np.float32).reshape(n)
    v["rot_0"] = 1.0
    if labels is not None:
        v["label"] = np.asarray(labels, np.uint8)
    header = ["ply", "format binary_little_endian 1.0", f"element vertex {n}"]
    header += [f"property float {p}" for p in PROPERTIES]
    if labels is not None:
        header.append("property uchar label")
    header.append("end_header")
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        f.write(("\n".join(header) + "\n").encode("ascii"))
        f.write(v.tobytes())


_PLY_TYPES = {"float": "<f4", "float32": "<f4", "double": "<f8", "float64": "<f8", "uchar": "u1",
              "uint8": "u1", "char": "i1", "int8": "i1", "short": "<i2", "ushort": "<u2", "int": "<i4",
              "int32": "<i4", "uint": "<u4", "uint32": "<u4"}


def read_ply(path: Path) -> PlyGaussians:
    """Read a binary little-endian 3DGS PLY (ours or another tool's; extra properties are ignored)."""
    with open(path, "rb") as f:
        if f.readline().strip() != b"ply":
            raise ValueError(f"{path}: not a PLY file")
        n = None
        props: list[tuple[str, str]] = []
        fmt = None
        while True:
            line = f.readline()
            if not line:
                raise ValueError(f"{path}: PLY header has no end_header")
            words = line.decode("ascii").split()
            if not words:
                continue
            if words[0] == "format":
                fmt = words[1]
            elif words[0] == "element":
                if words[1] != "vertex":
                    raise ValueError(f"{path}: unexpected element {words[1]!r}")
                n = int(words[2])
            elif words[0] == "property":
                props.append((words[2], _PLY_TYPES[words[1]]))
            elif words[0] == "end_header":
                break
        if fmt != "binary_little_endian" or n is None:
            raise ValueError(f"{path}: only binary_little_endian vertex PLYs are supported")
        v = np.frombuffer(f.read(), dtype=np.dtype(props), count=n)
    names = {p for p, _ in props}
    missing = [p for p in PROPERTIES if p not in names]
    if missing:
        raise ValueError(f"{path}: missing 3DGS properties {missing}")
    col = lambda *keys: np.stack([v[k].astype(np.float64) for k in keys], axis=1)  # noqa: E731
    return PlyGaussians(
        means=col("x", "y", "z"),
        colours=0.5 + SH_C0 * col("f_dc_0", "f_dc_1", "f_dc_2"),
        logit_opacities=v["opacity"].astype(np.float64),
        log_scales=col("scale_0", "scale_1", "scale_2"),
        rotations=col("rot_0", "rot_1", "rot_2", "rot_3"),
        labels=v["label"].astype(np.int64) if "label" in names else None,
    )
