"""Coordinate conventions, converted in this one place.

World frame (habitat): metres, +y up, the floor of a synthetic scene at y = 0.
Rotations on disk are unit quaternions ordered ``[x, y, z, w]`` (habitat's ``quat_to_coeffs``).
An agent's heading is a yaw about +y; ``yaw = 0`` looks along -z and ``turn_left`` increases yaw.

Camera frames:
- *habitat camera*: +x right, +y up, looks along -z (OpenGL).
- *OpenCV camera*: +x right, +y down, looks along +z. The Gaussian rasterizer and all pixel maths
  use this one; ``HABITAT_TO_OPENCV`` flips y and z.

Poses are 4x4 camera-to-world matrices (``c2w``) in the habitat camera convention unless a name says
``_cv``. Pixel (u, v) has its origin at the top-left corner of the image, u to the right, v down,
and pixel centres at half-integers.
"""

from __future__ import annotations

import math

import numpy as np

HABITAT_TO_OPENCV = np.diag([1.0, -1.0, -1.0, 1.0])  # [4, 4], its own inverse


def quat_from_yaw(yaw: float) -> np.ndarray:
    """Quaternion [x, y, z, w] of a rotation by ``yaw`` radians about +y."""
    return np.array([0.0, math.sin(yaw / 2.0), 0.0, math.cos(yaw / 2.0)])


def yaw_from_quat(quat_xyzw: np.ndarray) -> float:
    """Heading about +y of a rotation, radians in (-pi, pi]; exact for yaw-only quaternions."""
    rot = quat_to_matrix(quat_xyzw)
    forward = rot @ np.array([0.0, 0.0, -1.0])  # where the camera looks
    return math.atan2(-forward[0], -forward[2])


def quat_to_matrix(quat_xyzw: np.ndarray) -> np.ndarray:
    """3x3 rotation matrix of a quaternion [x, y, z, w] (normalised first)."""
    x, y, z, w = np.asarray(quat_xyzw, dtype=np.float64) / np.linalg.norm(quat_xyzw)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quat(rot: np.ndarray) -> np.ndarray:
    """Quaternion [x, y, z, w] with w >= 0 of a 3x3 rotation matrix (Shepperd's method)."""
    m = np.asarray(rot, dtype=np.float64)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0:
        s = math.sqrt(trace + 1.0) * 2
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        q = [0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        q = [(m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s]
    quat = np.array(q)
    quat /= np.linalg.norm(quat)
    return quat if quat[3] >= 0 else -quat


def pose_matrix(position: np.ndarray, quat_xyzw: np.ndarray) -> np.ndarray:
    """4x4 camera-to-world matrix from a position [3] and a quaternion [x, y, z, w]."""
    c2w = np.eye(4)
    c2w[:3, :3] = quat_to_matrix(quat_xyzw)
    c2w[:3, 3] = position
    return c2w


def look_at_rotation(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """3x3 rotation of a habitat camera at ``eye`` looking at ``target``, with no roll."""
    forward = np.asarray(target, dtype=np.float64) - np.asarray(eye, dtype=np.float64)
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 1.0, 0.0])
    if np.linalg.norm(right) < 1e-9:  # looking straight up or down: any right vector will do
        right = np.array([1.0, 0.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    return np.stack([right, up, -forward], axis=1)  # columns: camera x, y, z in world


def intrinsics(width: int, height: int, hfov_deg: float) -> np.ndarray:
    """3x3 pinhole intrinsics with square pixels and a horizontal field of view in degrees."""
    fx = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
    return np.array([[fx, 0.0, width / 2.0], [0.0, fx, height / 2.0], [0.0, 0.0, 1.0]])


def c2w_habitat_to_w2c_opencv(c2w: np.ndarray) -> np.ndarray:
    """World-to-camera matrix in the OpenCV camera convention from a habitat camera-to-world."""
    return HABITAT_TO_OPENCV @ np.linalg.inv(c2w)
