"""Planes in RGB-D frames, shared by the door detector (:mod:`.geometric`), the door
and handle estimation (:mod:`.estimation`) and the odometry check (:mod:`.relocalise`).

* the depth noise model (:func:`depth_sigma`, ``sigma(z) = k z^2``);
* the means of ``BLOCK`` x ``BLOCK`` depth blocks as world points (:func:`block_cloud`,
  cached for the last frame: the detector and the estimator both need it);
* planes through points: weighted least squares (:func:`fit_plane_lsq`) and RANSAC
  with per-point tolerances (:func:`ransac_plane`, optionally vertical planes only);
* a plane's own frame (:class:`PlaneFrame`: ``s`` along it to the image's right, ``z``
  up, ``d`` towards the camera) and the RGB image warped onto it (:func:`rectify`), in
  which a door is an axis-aligned rectangle at any viewing angle.

numpy and cv2 only (no simulator imports).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..interface import RGBDFrame

Z_UP = np.array([0.0, 0.0, 1.0])
DEPTH_SIGMA_K = 0.01
"""Depth noise model ``sigma(z) = k z^2`` (m, z in m): a D435i's, 1 cm at 1 m."""
BLOCK = 8
"""Side (px) of the depth blocks whose means RANSAC samples."""


def depth_sigma(z: np.ndarray, k: float = DEPTH_SIGMA_K) -> np.ndarray:
    """Depth noise (m) at depth ``z`` (m)."""
    return k * np.asarray(z) ** 2 + 1e-3


@dataclass(frozen=True)
class BlockCloud:
    """Means of BLOCK x BLOCK depth blocks: ``p_world`` (N, 3), their block indices
    ``ij`` (N, 2: row, column), depths ``z`` (N,), the grid shape and the fraction
    ``frac`` (N,) of each block's pixels that had depth."""

    p_world: np.ndarray
    ij: np.ndarray
    z: np.ndarray
    shape: tuple[int, int]
    frac: np.ndarray


_CLOUD_CACHE: list = []


def block_cloud(frame: RGBDFrame, block: int = BLOCK) -> BlockCloud:
    """World points of the block means of ``frame``'s depth (blocks with at least 30 %
    valid pixels; ``frac`` says how many). Cached for the last frame seen, since the
    detector and the estimator both need it."""
    for key, value in _CLOUD_CACHE:
        if key[0] is frame.depth and key[1] is frame.T_world_camera and key[2] == block:
            return value
    depth = frame.depth
    h, w = depth.shape
    gh, gw = h // block, w // block
    d = depth[: gh * block, : gw * block]
    valid = (d > 0).astype(np.float32)
    dsum = cv2.resize(d, (gw, gh), interpolation=cv2.INTER_AREA)
    frac = cv2.resize(valid, (gw, gh), interpolation=cv2.INTER_AREA)
    ok = frac >= 0.3
    i, j = np.nonzero(ok)
    z = dsum[i, j] / frac[i, j]
    u = j * block + (block - 1) / 2
    v = i * block + (block - 1) / 2
    p_cam = frame.intrinsics.backproject(u, v, z)
    T = frame.T_world_camera
    cloud = BlockCloud(p_cam @ T[:3, :3].T + T[:3, 3], np.stack([i, j], axis=1), z, (gh, gw), frac[i, j])
    _CLOUD_CACHE[:] = [((frame.depth, frame.T_world_camera, block), cloud)]
    return cloud


def fit_plane_lsq(points: np.ndarray, weights: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Weighted least-squares plane: (centroid, unit normal) minimising sum w (n.(p-c))^2."""
    w = np.ones(len(points)) if weights is None else weights
    c = (points * w[:, None]).sum(0) / w.sum()
    q = points - c
    cov = (q * w[:, None]).T @ q
    _, vecs = np.linalg.eigh(cov)
    return c, vecs[:, 0]


def ransac_plane(
    points: np.ndarray,
    tol: np.ndarray,
    iterations: int = 120,
    rng: np.random.Generator | None = None,
    vertical: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """RANSAC plane through ``points`` (N, 3) with per-point inlier tolerance ``tol``.

    ``vertical``: planes containing the z axis only (2-point samples in x-y). Returns
    (centroid, unit normal, inlier mask) after a least-squares refit, or None.
    """
    n_pts = len(points)
    if n_pts < 10:
        return None
    rng = rng or np.random.default_rng(0)
    if vertical:
        idx = rng.integers(0, n_pts, size=(iterations, 2))
        d = points[idx[:, 1], :2] - points[idx[:, 0], :2]
        normals = np.stack([-d[:, 1], d[:, 0], np.zeros(iterations)], axis=1)
    else:
        idx = rng.integers(0, n_pts, size=(iterations, 3))
        a, b, c = points[idx[:, 0]], points[idx[:, 1]], points[idx[:, 2]]
        normals = np.cross(b - a, c - a)
    norm = np.linalg.norm(normals, axis=1)
    good = norm > 1e-9
    if not good.any():
        return None
    normals = normals[good] / norm[good, None]
    anchors = points[idx[good, 0]]
    offsets = np.einsum("ij,ij->i", normals, anchors)
    # Score the hypotheses on at most 800 points; the winner's inliers on all of them.
    sub = rng.integers(0, n_pts, size=800) if n_pts > 800 else np.arange(n_pts)
    resid = np.abs(points[sub] @ normals.T - offsets)  # (n, K)
    counts = (resid < tol[sub, None]).sum(0)
    best = int(np.argmax(counts))
    inliers = np.abs(points @ normals[best] - offsets[best]) < tol
    if inliers.sum() < 10:
        return None
    for _ in range(2):
        c, n = fit_plane_lsq(points[inliers])
        if vertical:
            n = np.array([n[0], n[1], 0.0])
            n /= np.linalg.norm(n)
        inliers = np.abs((points - c) @ n) < tol
        if inliers.sum() < 10:
            return None
    return c, n, inliers


@dataclass(frozen=True)
class PlaneFrame:
    """A plane with in-plane axes: ``origin`` (world point), ``normal`` (unit, towards
    the camera), ``up`` (world z made orthogonal to the normal), ``right`` = up x normal
    (to the image's right as the camera looks at the plane). Plane coordinates
    ``(s, z, d)``: ``s`` along ``right``, ``z`` along ``up`` (measured from the world's
    z = 0 when ``origin`` is on z = 0), ``d`` along ``normal``."""

    origin: np.ndarray
    normal: np.ndarray
    up: np.ndarray
    right: np.ndarray

    @classmethod
    def from_plane(cls, point: np.ndarray, normal: np.ndarray, camera: np.ndarray) -> "PlaneFrame":
        n = normal / np.linalg.norm(normal)
        if np.dot(camera - point, n) < 0:
            n = -n
        up = Z_UP - np.dot(Z_UP, n) * n
        up /= np.linalg.norm(up)
        right = np.cross(up, n)
        # Origin: the plane's point below ``point`` at world z = 0 (so that plane z ~ height).
        origin = point - up * (point[2] / max(up[2], 1e-6))
        return cls(origin, n, up, right)

    @property
    def R(self) -> np.ndarray:
        """3x3 with columns right, up, normal (plane -> world)."""
        return np.stack([self.right, self.up, self.normal], axis=1)

    def to_plane(self, p_world: np.ndarray) -> np.ndarray:
        return (np.asarray(p_world) - self.origin) @ self.R

    def to_world(self, s, z, d=0.0) -> np.ndarray:
        s, z, d = np.broadcast_arrays(np.asarray(s, float), np.asarray(z, float), np.asarray(d, float))
        return self.origin + s[..., None] * self.right + z[..., None] * self.up + d[..., None] * self.normal

    def intersect_pixels(self, frame: RGBDFrame, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Plane coordinates (s, z) where the pixels' rays meet the plane, (N, 2)."""
        K = frame.intrinsics
        rays_cam = np.stack([(np.asarray(u, float) - K.cx) / K.fx, (np.asarray(v, float) - K.cy) / K.fy, np.ones(np.shape(u))], -1)
        T = frame.T_world_camera
        rays = rays_cam @ T[:3, :3].T
        c = T[:3, 3]
        denom = rays @ self.normal
        t = np.dot(self.origin - c, self.normal) / np.where(np.abs(denom) < 1e-9, np.nan, denom)
        p = c + t[:, None] * rays
        return self.to_plane(p)[:, :2]


def rectify(
    frame: RGBDFrame,
    plane: PlaneFrame,
    s0: float,
    s1: float,
    z0: float,
    z1: float,
    res: float | tuple[float, float],
    image: np.ndarray | None = None,
    interpolation: int = cv2.INTER_LINEAR,
):
    """Warp ``image`` (default the RGB) onto ``plane``: column c is ``s = s0 + c res_s``,
    row r is ``z = z1 - r res_z`` (``res`` = res_s or (res_s, res_z)). Returns
    (rectified, valid mask of pixels that came from inside the image, H) with H mapping
    rectified (c, r, 1) to image pixel centres (u, v, 1)."""
    res_s, res_z = (res, res) if np.isscalar(res) else res
    T = frame.T_world_camera
    R_cw = T[:3, :3].T
    t_cw = -R_cw @ T[:3, 3]
    corner = plane.to_world(s0, z1)
    M = np.stack([R_cw @ plane.right * res_s, -R_cw @ plane.up * res_z, R_cw @ corner + t_cw], axis=1)
    H = frame.intrinsics.K @ M
    w = max(int(np.ceil((s1 - s0) / res_s)) + 1, 2)
    h = max(int(np.ceil((z1 - z0) / res_z)) + 1, 2)
    src = frame.rgb if image is None else image
    flags = interpolation | cv2.WARP_INVERSE_MAP
    out = cv2.warpPerspective(src, H, (w, h), flags=flags, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    ones = np.full(frame.depth.shape, 255, np.uint8)
    ok = cv2.warpPerspective(ones, H, (w, h), flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP, borderValue=0) > 0
    return out, ok, H
