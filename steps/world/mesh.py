"""Triangle-mesh primitives for the synthetic world (habitat world frame: metres, +y up).

A :class:`Primitive` is one textured triangle list with flat per-face normals and UVs that tile
the material's texture every ``uv_scale`` metres. Builders return primitives in an object's local
frame; :func:`transformed` places them in the world.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass
class Primitive:
    positions: np.ndarray  # [V, 3] float32, metres
    normals: np.ndarray  # [V, 3] float32, unit
    uvs: np.ndarray  # [V, 2] float32, texture repeats
    indices: np.ndarray  # [F, 3] uint32
    material: int  # index into the owner's material (texture) list

    @property
    def triangle_count(self) -> int:
        return int(self.indices.shape[0])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.positions.min(axis=0), self.positions.max(axis=0)


def _finish(positions, normals, uvs, indices, material) -> Primitive:
    return Primitive(
        np.asarray(positions, np.float32),
        np.asarray(normals, np.float32),
        np.asarray(uvs, np.float32),
        np.asarray(indices, np.uint32).reshape(-1, 3),
        int(material),
    )


def box(
    size: tuple[float, float, float],
    centre: tuple[float, float, float],
    material: int,
    uv_scale: float = 1.0,
    faces: str = "+x-x+y-y+z-z",
) -> Primitive:
    """Axis-aligned box; ``faces`` lists which of its six faces to emit (e.g. no bottom)."""
    half = np.asarray(size, np.float64) / 2.0
    c = np.asarray(centre, np.float64)
    positions, normals, uvs, indices = [], [], [], []
    axes = {"x": 0, "y": 1, "z": 2}
    for k in range(0, len(faces), 2):
        sign = 1.0 if faces[k] == "+" else -1.0
        axis = axes[faces[k + 1]]
        u_axis, v_axis = [a for a in range(3) if a != axis]
        if axis == 1:  # keep floor-like faces reading along x and z
            u_axis, v_axis = 0, 2
        normal = np.zeros(3)
        normal[axis] = sign
        base = len(positions)
        corners = ((-1, -1), (1, -1), (1, 1), (-1, 1))
        for cu, cv in corners:
            p = c.copy()
            p[axis] += sign * half[axis]
            p[u_axis] += cu * half[u_axis]
            p[v_axis] += cv * half[v_axis]
            positions.append(p)
            normals.append(normal)
            # Texture coordinates in metres along the face (vertical faces read upright).
            uvs.append((p[u_axis] / uv_scale, p[v_axis] / uv_scale))
        tri = [(0, 1, 2), (0, 2, 3)] if sign > 0 else [(0, 2, 1), (0, 3, 2)]
        for t in tri:
            indices.append([base + t[0], base + t[1], base + t[2]])
    return _finish(positions, normals, uvs, indices, material)


def frustum(
    radius_bottom: float,
    radius_top: float,
    height: float,
    base_centre: tuple[float, float, float],
    material: int,
    segments: int = 20,
    caps: bool = True,
    uv_scale: float = 1.0,
) -> Primitive:
    """A vertical cylinder or cone frustum standing on ``base_centre``."""
    cx, cy, cz = base_centre
    positions, normals, uvs, indices = [], [], [], []
    slope = (radius_bottom - radius_top) / max(height, 1e-9)
    circumference = 2 * math.pi * max(radius_bottom, radius_top)
    for s in range(segments):
        a0 = 2 * math.pi * s / segments
        a1 = 2 * math.pi * (s + 1) / segments
        base = len(positions)
        for a, r, y in ((a0, radius_bottom, 0.0), (a1, radius_bottom, 0.0), (a1, radius_top, height), (a0, radius_top, height)):
            positions.append((cx + r * math.cos(a), cy + y, cz + r * math.sin(a)))
            am = 0.5 * (a0 + a1)
            n = np.array([math.cos(am), slope, math.sin(am)])
            normals.append(n / np.linalg.norm(n))
            uvs.append((a / (2 * math.pi) * circumference / uv_scale, y / uv_scale))
        indices += [[base, base + 3, base + 2], [base, base + 2, base + 1]]
    if caps:
        for y, r, ny in ((0.0, radius_bottom, -1.0), (height, radius_top, 1.0)):
            if r <= 0:
                continue
            centre_index = len(positions)
            positions.append((cx, cy + y, cz))
            normals.append((0, ny, 0))
            uvs.append((0.5, 0.5))
            for s in range(segments):
                a = 2 * math.pi * s / segments
                positions.append((cx + r * math.cos(a), cy + y, cz + r * math.sin(a)))
                normals.append((0, ny, 0))
                uvs.append((r * math.cos(a) / uv_scale, r * math.sin(a) / uv_scale))
            for s in range(segments):
                i0 = centre_index + 1 + s
                i1 = centre_index + 1 + (s + 1) % segments
                indices.append([centre_index, i0, i1] if ny > 0 else [centre_index, i1, i0])
    return _finish(positions, normals, uvs, indices, material)


def ellipsoid(
    radii: tuple[float, float, float],
    centre: tuple[float, float, float],
    material: int,
    rings: int = 10,
    segments: int = 16,
    uv_scale: float = 1.0,
) -> Primitive:
    """A UV-sphere scaled to an ellipsoid, with smooth normals."""
    rx, ry, rz = radii
    positions, normals, uvs, indices = [], [], [], []
    for i in range(rings + 1):
        theta = math.pi * i / rings
        for j in range(segments + 1):
            phi = 2 * math.pi * j / segments
            unit = np.array([math.sin(theta) * math.cos(phi), math.cos(theta), math.sin(theta) * math.sin(phi)])
            positions.append((centre[0] + rx * unit[0], centre[1] + ry * unit[1], centre[2] + rz * unit[2]))
            n = unit / np.array([rx, ry, rz])
            normals.append(n / max(np.linalg.norm(n), 1e-9))
            uvs.append((j / segments * 2 * math.pi * max(rx, rz) / uv_scale, i / rings * math.pi * ry / uv_scale))
    for i in range(rings):
        for j in range(segments):
            a = i * (segments + 1) + j
            b = a + segments + 1
            indices += [[a, a + 1, b], [a + 1, b + 1, b]]
    return _finish(positions, normals, uvs, indices, material)


def transformed(primitive: Primitive, yaw: float, translation: tuple[float, float, float]) -> Primitive:
    """Rotate a primitive by ``yaw`` radians about +y, then translate it."""
    c, s = math.cos(yaw), math.sin(yaw)
    # Rotation about +y: x' = c x + s z, z' = -s x + c z (habitat's turn_left is +yaw).
    rot = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], np.float32)
    return Primitive(
        primitive.positions @ rot.T + np.asarray(translation, np.float32),
        primitive.normals @ rot.T,
        primitive.uvs.copy(),
        primitive.indices.copy(),
        primitive.material,
    )


def bounds_of(primitives: list[Primitive]) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned bounds (min [3], max [3]) of several primitives."""
    lows, highs = zip(*(p.bounds() for p in primitives))
    return np.min(lows, axis=0), np.max(highs, axis=0)


def surface_area(primitives: list[Primitive]) -> float:
    """Total triangle area in square metres."""
    total = 0.0
    for p in primitives:
        tri = p.positions[p.indices.astype(np.int64)]  # [F, 3, 3]
        total += 0.5 * float(np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum())
    return total
