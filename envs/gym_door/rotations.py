"""Rotation helpers in numpy: the continuous 6-D representation (Zhou et al. 2019) and quaternions.

rot6d is the first two COLUMNS of the rotation matrix, `[R[:, 0], R[:, 1]]`; the torch twins in
`lerobot_objectcentric/geometry.py` use the same convention.
"""

import numpy as np


def matrix_to_rot6d(matrix: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) -> rot6d (..., 6)."""
    matrix = np.asarray(matrix)
    return np.concatenate([matrix[..., :, 0], matrix[..., :, 1]], axis=-1)


def rot6d_to_matrix(rot6d: np.ndarray, eps: float = 1e-8) -> np.ndarray:
    """rot6d (..., 6) -> rotation matrices (..., 3, 3) by Gram-Schmidt.

    Raises:
        ValueError: if a column is (nearly) zero or the two columns are (nearly) parallel.
    """
    rot6d = np.asarray(rot6d, dtype=np.float64)
    a1, a2 = rot6d[..., :3], rot6d[..., 3:6]
    n1 = np.linalg.norm(a1, axis=-1, keepdims=True)
    if np.any(n1 < eps):
        raise ValueError("rot6d: the first column is (nearly) zero.")
    b1 = a1 / n1
    u2 = a2 - np.sum(b1 * a2, axis=-1, keepdims=True) * b1
    n2 = np.linalg.norm(u2, axis=-1, keepdims=True)
    if np.any(n2 < eps):
        raise ValueError("rot6d: the second column is (nearly) zero or parallel to the first.")
    b2 = u2 / n2
    b3 = np.cross(b1, b2)
    return np.stack([b1, b2, b3], axis=-1)


def quat_to_matrix(quat: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) (4,) -> rotation matrix (3, 3)."""
    w, x, y, z = np.asarray(quat, dtype=np.float64) / np.linalg.norm(quat)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def rotation_about_z(angle: float) -> np.ndarray:
    """Rotation matrix (3, 3) of `angle` [rad] about +Z."""
    cos, sin = np.cos(angle), np.sin(angle)
    return np.array([[cos, -sin, 0.0], [sin, cos, 0.0], [0.0, 0.0, 1.0]])


def rotation_about_axis(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix (3, 3) of `angle` [rad] about the unit vector `axis` (3,) (Rodrigues)."""
    x, y, z = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    skew = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + np.sin(angle) * skew + (1.0 - np.cos(angle)) * skew @ skew
