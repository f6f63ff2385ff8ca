"""Rigid-body helpers on 4x4 homogeneous transforms (numpy only).

Naming: ``T_a_b`` maps coordinates of a point in frame ``b`` into frame ``a`` (p_a = T_a_b @ p_b).
Units are metres and radians throughout.
"""

from __future__ import annotations

import numpy as np


def inv(T_a_b: np.ndarray) -> np.ndarray:
    """Inverse of a rigid transform (or a stack of them, shape (..., 4, 4)); returns ``T_b_a``."""
    R = T_a_b[..., :3, :3]
    t = T_a_b[..., :3, 3]
    out = np.zeros_like(T_a_b)
    Rt = np.swapaxes(R, -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, t)
    out[..., 3, 3] = 1.0
    return out


def transform_points(T_a_b: np.ndarray, points_b: np.ndarray) -> np.ndarray:
    """Map (N, 3) points from frame b into frame a."""
    return points_b @ T_a_b[:3, :3].T + T_a_b[:3, 3]


def rot_z(yaw: float) -> np.ndarray:
    """3x3 rotation about +z by ``yaw`` radians."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def make_T(R: np.ndarray | None = None, t: np.ndarray | None = None) -> np.ndarray:
    """Assemble a 4x4 transform from a 3x3 rotation and a 3-vector translation."""
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if t is not None:
        T[:3, 3] = t
    return T


def se2_to_T(x: float, y: float, yaw: float, z: float = 0.0) -> np.ndarray:
    """Planar pose (x, y, yaw) lifted to a 4x4 transform at height ``z``."""
    return make_T(rot_z(yaw), np.array([x, y, z]))


def yaw_of(T: np.ndarray) -> float:
    """Heading (rotation about z) of a transform, radians in (-pi, pi]."""
    return float(np.arctan2(T[1, 0], T[0, 0]))


def rotation_angle(R: np.ndarray) -> float:
    """Angle (radians) of a 3x3 rotation matrix."""
    c = (np.trace(R) - 1.0) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """Axis times angle (radians, the SO(3) log) of a 3x3 rotation matrix; closed form, with scipy's
    for angles within 1e-3 rad of pi, where the closed form loses its axis."""
    theta = rotation_angle(R)
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if theta < 1e-6:
        return 0.5 * w  # sin(theta) ~ theta
    if np.pi - theta < 1e-3:
        from scipy.spatial.transform import Rotation

        return Rotation.from_matrix(R).as_rotvec()
    return w * (theta / (2.0 * np.sin(theta)))


def relative_errors(T_est: np.ndarray, T_true: np.ndarray) -> tuple[float, float]:
    """Translation (m) and rotation (rad) of ``inv(T_true) @ T_est``."""
    E = inv(T_true) @ T_est
    return float(np.linalg.norm(E[:3, 3])), rotation_angle(E[:3, :3])


def path_length(positions: np.ndarray) -> np.ndarray:
    """Cumulative distance (m) along an (N, 3) polyline, starting at 0."""
    steps = np.linalg.norm(np.diff(positions, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)])


def is_rigid(T: np.ndarray, tol: float = 1e-4) -> bool:
    """True if T is a proper 4x4 rigid transform (orthonormal rotation, det +1, last row 0 0 0 1)."""
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        return False
    R = T[:3, :3]
    with np.errstate(over="ignore", invalid="ignore"):  # a hostile message's huge entries: not rigid
        return (
            np.abs(R @ R.T - np.eye(3)).max() <= tol
            and abs(np.linalg.det(R) - 1.0) < tol
            and np.abs(T[3] - [0, 0, 0, 1]).max() <= tol
        )


def orthonormalize(poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The nearest rigid transforms (SVD: the closest rotation in the Frobenius norm) of poses (N, 4, 4)
    whose rotation blocks are not exactly orthonormal (a file that rounds them to a few decimals), and
    each pose's deviation ``max |R^T R - I|`` before the repair."""
    P = np.array(poses, float, copy=True)
    R = P[:, :3, :3]
    dev = np.abs(np.swapaxes(R, 1, 2) @ R - np.eye(3)).max(axis=(1, 2))
    U, _, Vt = np.linalg.svd(R)
    D = np.ones((len(P), 3))
    D[:, 2] = np.sign(np.linalg.det(U @ Vt))  # a proper rotation, never a reflection
    P[:, :3, :3] = (U * D[:, None, :]) @ Vt
    P[:, 3] = [0.0, 0.0, 0.0, 1.0]
    return P, dev


def skew(v: np.ndarray) -> np.ndarray:
    """3x3 cross-product matrix: ``skew(a) @ b == np.cross(a, b)``."""
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def align_xyz_yaw(est: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """4-DoF (x, y, z, yaw) alignment of positions (N, 3) onto others: 2D Umeyama in x-y, mean z offset.
    Unlike a full SE(3) fit it stays determined on a straight trajectory (no roll about the line)."""
    a, b = est[:, :2] - est[:, :2].mean(0), gt[:, :2] - gt[:, :2].mean(0)
    yaw = np.arctan2((a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]).sum(), (a * b).sum())
    c, s_ = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:2, :2] = [[c, -s_], [s_, c]]
    T[:2, 3] = gt[:, :2].mean(0) - T[:2, :2] @ est[:, :2].mean(0)
    T[2, 3] = gt[:, 2].mean() - est[:, 2].mean()
    return T


def reanchor(T_odom_frames: np.ndarray, kf_frames: np.ndarray, T_odom_kf: np.ndarray,
             T_est_kf: np.ndarray) -> np.ndarray:
    """Every frame's pose re-anchored on its latest keyframe's estimate: frame f after keyframe k (frame
    index ``kf_frames[k]``, odometry pose ``T_odom_kf[k]``, estimate ``T_est_kf[k]``) becomes
    ``T_est_kf[k] T_odom_kf[k]^-1 T_odom_frames[f]``; frames before the first keyframe keep their pose."""
    out = T_odom_frames.copy()
    order = np.argsort(kf_frames, kind="stable")
    starts = np.asarray(kf_frames)[order]
    for f in range(len(T_odom_frames)):
        idx = np.searchsorted(starts, f, side="right") - 1
        if idx < 0:
            continue
        k = order[idx]
        out[f] = T_est_kf[k] @ np.linalg.inv(T_odom_kf[k]) @ T_odom_frames[f]
    return out
