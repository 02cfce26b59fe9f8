"""The default door detector: geometric RGB-D, no learned weights.

A door leaf is a colour-homogeneous rectangle, 0.6-1.3 m wide and 1.8-2.4 m tall,
standing on the floor in (or a few cm behind) a vertical plane, bounded by colour steps
(the casing around it). The detector looks for exactly that:

1. **Vertical planes.** Depth is averaged over 8x8 blocks (noise /8); sequential RANSAC
   on the block means, constrained to planes containing the world's z axis (a 2-point
   line fit in x-y), finds up to ``max_planes`` walls, each with ``min_plane_blocks``
   supporting blocks or more.
2. **Rectification.** Each wall's part of the image is warped onto the wall at
   ``resolution`` m per pixel, in metric (s along the wall, z up), where a door is an
   axis-aligned rectangle at any viewing angle. Pixels whose depth is far from the wall
   (furniture in front of it, an open doorway behind) are masked out.
3. **Regions.** Colour steps (Sobel on RGB) cut the rectified wall into regions; each
   region is tested as a leaf: its width, its top (a real edge at door height, or cut
   by the image's top), its bottom (near the floor, or cut by the image's bottom),
   straight vertical sides, a nearly full bounding box, at least one side that is a
   real edge (not the image border: 3 cm past its colour step are in view). A region
   cut by the image on one side *and* at the top could as well be the wall beside a
   casing: it must hold a lever-sized hole at handle height (the handle) to count. So
   must one cut at the top *and* the bottom with under a metre in view (close up: a
   camera 1.2-1.8 m from a leaf sees 0.95-1.4 m of it), which could as well be a band of
   wall between two colour steps; at least ``min_height`` must be in view.

The score (0-1) grows with the fill of the bounding box, the share of the outline
(left, right, top, handle) actually seen and the height in view. The mask of each
:class:`Detection2D` is the leaf's quadrilateral in the image.

Tested for no false detections on walls, corners and furniture of every scene (random
poses, random looks; in random rooms 96 views by default, 0 in 1,608 with
``DORA_BT_NO_DOOR_VIEWS=1608``, half of them facing a wall from 1-2 m), and for every
view of the issue's grid where the leaf is in view.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..interface import RGBDFrame
from .detection import Detection2D
from .planes import BLOCK, DEPTH_SIGMA_K, PlaneFrame, block_cloud, depth_sigma, ransac_plane, rectify


@dataclass(frozen=True)
class DoorCandidate:
    """A leaf found on a wall plane: its plane and extent in plane coordinates (m)."""

    plane: PlaneFrame
    s0: float
    s1: float
    z0: float
    z1: float
    top_seen: bool
    bottom_seen: bool
    left_seen: bool
    right_seen: bool
    score: float


class GeometricDoorDetector:
    """Finds door leaves in RGB-D frames by geometry and colour (see the module docstring).

    Lengths in m. ``max_range``: ignore depth beyond this. ``edge_step``: the colour step
    (0-255 RGB units per rectified pixel, in the strongest channel) that separates regions.
    ``min_height``: the least height of leaf in view (0.7 m: the lever low, at 0.85 m,
    and the camera 1.2 m from the leaf at 1.27 m height sees it from 0.8 m up).
    ``turned_min_width``: the least width of a leaf on a plane turned from the wall (ajar),
    part of which the jamb may hide. ``turned_deg``: the turn from the wall (deg) of the leaves
    looked for where no door stands on the walls (:meth:`_turned_planes`).
    """

    def __init__(
        self,
        *,
        width_range: tuple[float, float] = (0.6, 1.3),
        top_range: tuple[float, float] = (1.8, 2.4),
        resolution: float = 0.01,
        max_planes: int = 3,
        min_plane_blocks: int = 250,
        max_range: float = 6.5,
        edge_step: float = 6.0,
        min_score: float = 0.3,
        min_height: float = 0.7,
        turned_min_width: float = 0.5,
        turned_deg: tuple[float, float] = (5.0, 70.0),
        floor_z: float = 0.0,
        depth_sigma_k: float = DEPTH_SIGMA_K,
        seed: int = 0,
    ):
        self.width_range = width_range
        self.top_range = top_range
        self.resolution = resolution
        self.max_planes = max_planes
        self.min_plane_blocks = min_plane_blocks
        self.max_range = max_range
        self.edge_step = edge_step
        self.min_score = min_score
        self.min_height = min_height
        self.turned_min_width = turned_min_width
        self.turned_deg = turned_deg
        self.floor_z = floor_z
        self.depth_sigma_k = depth_sigma_k
        self.seed = seed

    # -- Detector protocol ---------------------------------------------------------
    def detect(self, frame: RGBDFrame) -> list[Detection2D]:
        """Door leaves in ``frame``, best score first (label 'door', with masks)."""
        out = []
        for cand in self.candidates(frame):
            det = self._to_detection(frame, cand)
            if det is not None:
                out.append(det)
        out.sort(key=lambda d: -d.score)
        return out

    # -- steps -------------------------------------------------------------------
    def planes(self, frame: RGBDFrame) -> list[tuple[PlaneFrame, np.ndarray]]:
        """Vertical planes in view: (plane frame, their blocks' plane coordinates)."""
        cloud = block_cloud(frame)
        p, z = cloud.p_world, cloud.z
        keep = (cloud.frac > 0.6) & (z < self.max_range) & (p[:, 2] > self.floor_z + 0.15) & (p[:, 2] < self.floor_z + 2.7)
        p, z = p[keep], z[keep]
        p_all = p
        tol_all = 3.0 * depth_sigma(z, self.depth_sigma_k) / BLOCK + 0.02
        cam = frame.T_world_camera[:3, 3]
        rng = np.random.default_rng(self.seed)
        out = []
        for _ in range(self.max_planes):
            if len(p) < self.min_plane_blocks:
                break
            tol = 3.0 * depth_sigma(z, self.depth_sigma_k) / BLOCK + 0.02
            fit = ransac_plane(p, tol, iterations=100, rng=rng, vertical=True)
            if fit is None or fit[2].sum() < self.min_plane_blocks:
                break
            c, n, inl = fit
            pf = PlaneFrame.from_plane(c, n, cam)
            if out:
                # A plane found after a wall (a leaf left ajar, turned from it) spans all the
                # blocks on it, also those the wall's band took: its hinge side lies within
                # that band, and without it the leaf was cut to half its width.
                on = np.abs((p_all - c) @ pf.normal) < tol_all
                out.append((pf, pf.to_plane(p_all[on])))
            else:
                out.append((pf, pf.to_plane(p[inl])))
            # Remove the wall with a generous band: a recessed leaf belongs to it.
            near = np.abs((p - c) @ pf.normal) < np.maximum(tol, 0.12)
            p, z = p[~near], z[~near]
        return out

    def candidates(self, frame: RGBDFrame) -> list[DoorCandidate]:
        out = []
        planes = self.planes(frame)
        for i, (pf, q) in enumerate(planes):
            out.extend(self._leaves_on(frame, pf, q, turned=i > 0))
        if not out and planes:
            # Nothing on the walls: a leaf turned a little out of the first (ajar) lies partly
            # within the band that took the wall, and what is left of it is too narrow for a
            # plane of its own; on the wall's plane its free side runs slanted, not straight.
            for pf, q in self._turned_planes(frame, planes[0][0]):
                out.extend(self._leaves_on(frame, pf, q, turned=True))
        return out

    def _turned_planes(self, frame: RGBDFrame, wall: PlaneFrame) -> list[tuple[PlaneFrame, np.ndarray]]:
        """Vertical planes turned ``turned_deg`` from ``wall`` among the points off it by more
        than the depth noise (not the generous band of :meth:`planes`), each with every block on
        it (the hinge side, within the wall's band, too). A pull door 12 deg ajar stood only
        0.18 m off its wall at the free edge (ajar campaign seed 313, episode 4: never found)."""
        cloud = block_cloud(frame)
        p, z = cloud.p_world, cloud.z
        keep = (cloud.frac > 0.6) & (z < self.max_range) & (p[:, 2] > self.floor_z + 0.15) & (p[:, 2] < self.floor_z + 2.7)
        p, z = p[keep], z[keep]
        tol = 3.0 * depth_sigma(z, self.depth_sigma_k) / BLOCK + 0.02
        off = np.abs((p - wall.origin) @ wall.normal) > tol
        rest = p[off]
        if len(rest) < self.min_plane_blocks:
            return []
        fit = ransac_plane(rest, tol[off], iterations=100, rng=np.random.default_rng(self.seed + 1), vertical=True)
        if fit is None or fit[2].sum() < self.min_plane_blocks:
            return []
        c, n, _ = fit
        turn = float(np.degrees(np.arccos(min(1.0, abs(float(n @ wall.normal))))))
        lo, hi = self.turned_deg
        if not lo <= turn <= hi:
            return []
        pf = PlaneFrame.from_plane(c, n, frame.T_world_camera[:3, 3])
        on = np.abs((p - c) @ pf.normal) < tol
        return [(pf, pf.to_plane(p[on]))]

    def _leaves_on(self, frame: RGBDFrame, pf: PlaneFrame, q: np.ndarray, turned: bool = False) -> list[DoorCandidate]:
        res = self.resolution
        s0, s1 = np.percentile(q[:, 0], [0.5, 99.5])
        s0, s1 = s0 - 0.1, s1 + 0.1
        if s1 - s0 > 8.0:
            mid = np.median(q[:, 0])
            s0, s1 = max(s0, mid - 4.0), min(s1, mid + 4.0)
        z0, z1 = self.floor_z - 0.05, self.floor_z + 2.65
        img, inside, H = rectify(frame, pf, s0, s1, z0, z1, res)
        hr, wr = inside.shape
        # Depth consistency with the wall, from the block means (cheap, noise /8).
        near = self._near_wall_mask(frame, pf)
        S = np.array([[1.0 / BLOCK, 0, -(BLOCK - 1) / (2 * BLOCK)], [0, 1.0 / BLOCK, -(BLOCK - 1) / (2 * BLOCK)], [0, 0, 1]])
        near_r = cv2.warpPerspective(near, S @ H, (wr, hr), flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP, borderValue=0)
        # Stay clear of the image border: its pixels are half outside.
        inside = cv2.erode(inside.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
        valid = inside & (near_r > 0)
        # Colour steps: Sobel per RGB channel (gain 4), |gx| + |gy|, the strongest channel.
        g = cv2.add(cv2.convertScaleAbs(cv2.Sobel(img, cv2.CV_16S, 1, 0, ksize=3), alpha=0.25),
                    cv2.convertScaleAbs(cv2.Sobel(img, cv2.CV_16S, 0, 1, ksize=3), alpha=0.25))
        edge = cv2.max(cv2.max(g[:, :, 0], g[:, :, 1]), g[:, :, 2]) > self.edge_step
        flat = (valid & ~edge).astype(np.uint8)
        n, lbl, stats, _ = cv2.connectedComponentsWithStats(flat, connectivity=4)
        cands = []
        w_lo, w_hi = self.width_range
        if turned:
            # A plane found after the wall: a leaf turned out of it (ajar). Turned away from the
            # robot, it stands behind the jamb, which hides its hinge side: a 0.71 m leaf 12 deg
            # ajar showed 0.59 m of flat leaf (ajar campaign seed 311, episode 13, never found).
            w_lo = min(w_lo, self.turned_min_width)
        for k in range(1, n):
            x, y, w, h, area = stats[k]
            wm, hm = w * res, h * res
            if not (w_lo <= wm <= w_hi) or hm < self.min_height or area < 0.5 * w * h:
                continue
            cand = self._check_leaf(pf, lbl == k, valid, x, y, w, h, area, s0, z1)
            if cand is not None and cand.score >= self.min_score:
                cands.append(cand)
        return cands

    def _near_wall_mask(self, frame: RGBDFrame, pf: PlaneFrame) -> np.ndarray:
        cloud = block_cloud(frame)
        d = (cloud.p_world - pf.origin) @ pf.normal
        ok = (np.abs(d) < 0.15) & (cloud.z < self.max_range)
        m = np.zeros(cloud.shape, np.uint8)
        m[cloud.ij[ok, 0], cloud.ij[ok, 1]] = 1
        return m

    def _check_leaf(self, pf, comp, valid, x, y, w, h, area, s0, z1) -> DoorCandidate | None:
        res = self.resolution
        hr, wr = comp.shape
        z_top, z_bot = z1 - y * res, z1 - (y + h - 1) * res
        # Straight sides: per-row first/last columns of the region (rows in its middle).
        rows = np.arange(y + h // 6, y + h - h // 6)
        sub = comp[rows, x : x + w]
        has = sub.any(1)
        if has.mean() < 0.9:
            return None
        first = np.argmax(sub, axis=1)[has]
        last = w - 1 - np.argmax(sub[:, ::-1], axis=1)[has]
        # A side is judged on the rows where what lies just beyond it is the wall's plane (the
        # casing's colour step, the wall): where something stands in front of the leaf (a box
        # in a pull door's swing) the region ends on it instead, and those rows say nothing
        # of the side. Where most rows are cut so, all of them count.
        r_has = rows[has]
        for side, step in ((first, -1), (last, 1)):
            cols = np.clip(x + side + step * 2, 0, wr - 1)
            clear = valid[r_has, cols]
            ok = side[clear] if clear.mean() >= 0.5 else side
            if np.percentile(np.abs(ok - np.median(ok)), 90) * res > 0.03:
                return None
        fill = area / max(valid[y : y + h, x : x + w].sum(), 1)
        if fill < 0.85:
            return None

        def seen(r0, r1, c0, c1):
            """A side is a real edge if what lies beyond it is in view (not the border)."""
            if r0 < 0 or c0 < 0 or r1 > hr or c1 > wr or r1 <= r0 or c1 <= c0:
                return False
            return valid[r0:r1, c0:c1].mean() > 0.97

        pad = max(2, int(round(0.02 / res)))
        span = max(3, int(round(0.08 / res)))
        mid_rows = (y + h // 4, y + h - h // 4)
        mid_cols = (x + w // 4, x + w - w // 4)
        # Beside a wide leaf seen close up only a few cm of casing are in view: 3 cm just
        # past the colour step tell a real side from the image's border.
        pad_s, span_s = max(1, int(round(0.01 / res))), max(3, int(round(0.03 / res)))
        left = seen(*mid_rows, x - pad_s - span_s, x - pad_s)
        right = seen(*mid_rows, x + w + pad_s, x + w + pad_s + span_s)
        top = seen(y - pad - span, y - pad, *mid_cols)
        bottom = seen(y + h + pad, y + h + pad + span, *mid_cols)
        if not (left or right):
            return None
        handle = self._has_handle(comp, valid, x, y, w, h, z1)
        # A region cut by the image on one side and at the top could be the wall beside a
        # casing as well as a leaf: only a handle tells them apart.
        if not (left and right) and not top and not handle:
            return None
        # Close up, less than a metre of leaf in view, cut by the image at the top and
        # the bottom: a band of wall between two colour steps looks the same. Only the
        # handle tells them apart.
        if not top and not bottom and h * res < 1.0 and not handle:
            return None
        t_lo, t_hi = self.top_range
        if top:
            if not t_lo <= z_top - self.floor_z <= t_hi:
                return None
        elif z_top < self.floor_z + 1.5:
            return None
        if bottom and z_bot > self.floor_z + 0.2:
            return None
        # Score: fill, straightness, how much of the outline is a real edge, visible height.
        outline = (left + right + top + handle) / 4.0
        # Visible height: 1.6 m of leaf counts as all of it; close up, where the field of
        # view holds less, a metre with the handle in it does.
        vis = min(1.0, (z_top - max(z_bot, self.floor_z)) / (1.0 if handle and not (top or bottom) else 1.6))
        score = float(np.clip((fill - 0.8) / 0.15, 0, 1) * (0.4 + 0.6 * outline) * vis)
        return DoorCandidate(
            plane=pf,
            s0=s0 + x * res,
            s1=s0 + (x + w) * res,
            z0=max(z_bot, self.floor_z) if bottom else z_bot,
            z1=z_top,
            top_seen=top,
            bottom_seen=bottom,
            left_seen=left,
            right_seen=right,
            score=score,
        )

    def _has_handle(self, comp, valid, x, y, w, h, z1) -> bool:
        """Whether the region has a lever-sized hole at handle height (0.7-1.35 m)."""
        res = self.resolution
        r0 = max(y, int((z1 - (self.floor_z + 1.35)) / res))
        r1 = min(y + h, int((z1 - (self.floor_z + 0.7)) / res))
        m = max(2, int(0.02 / res))
        if r1 - r0 < 3 or w <= 2 * m:
            return False
        hole = (~comp[r0:r1, x + m : x + w - m] & valid[r0:r1, x + m : x + w - m]).astype(np.uint8)
        n, _, stats, _ = cv2.connectedComponentsWithStats(hole, connectivity=8)
        for k in range(1, n):
            bx, by, bw, bh, area = stats[k]
            if 0.04 <= bw * res <= 0.3 and bh * res <= 0.12 and area * res * res >= 6e-4:
                return True
        return False

    def _to_detection(self, frame: RGBDFrame, cand: DoorCandidate) -> Detection2D | None:
        K = frame.intrinsics
        corners = cand.plane.to_world(
            np.array([cand.s0, cand.s1, cand.s1, cand.s0]), np.array([cand.z1, cand.z1, cand.z0, cand.z0])
        )
        T = frame.T_world_camera
        p_cam = (corners - T[:3, 3]) @ T[:3, :3]
        if np.any(p_cam[:, 2] <= 0.05):
            return None
        uv = K.project(p_cam) + 0.5  # pixel centres -> continuous box coordinates
        mask = np.zeros((K.height, K.width), np.uint8)
        cv2.fillConvexPoly(mask, np.round(uv - 0.5).astype(np.int32), 1)
        if not mask.any():
            return None
        x0, y0 = np.clip(uv.min(0), 0, [K.width, K.height])
        x1, y1 = np.clip(uv.max(0), 0, [K.width, K.height])
        return Detection2D("door", float(cand.score), float(x0), float(y0), float(x1), float(y1), mask.astype(bool))
