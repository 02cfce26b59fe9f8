"""Cabinet fronts in RGB-D: the counter's face, the bar handles standing off it, and for
the front a handle belongs to, its vertical seams: whether it is a drawer or a cabinet
door, and where a door's hinge is.

* The face: a vertical RANSAC plane (:func:`dora_bt.perception.planes.ransac_plane`)
  through the depth blocks between 0.15 m and 0.86 m above the floor (under the worktop).
* Handles: depth pixels 2.2-6.5 cm in front of the face, as a 5 mm grid on the face's
  plane, in connected components; a component 6-35 cm long and at most 5 cm tall is a
  horizontal bar (its posts go with it). Its middle, on the bar's axis, is its depth
  (the bar's near surface) plus the bar's radius behind it.
* The front: the RGB warped onto the face (:func:`~dora_bt.perception.planes.rectify`,
  2 mm a pixel), the row 3 cm below the bar scanned from the bar outwards, left and
  right, for the first vertical seam (the carcass, dark, seen between two fronts: a
  colour far from the front's own, sampled there beside the bar). A handle in the middle
  of its front is a drawer's; one near an edge is a door's, hinged at the far edge.

numpy and cv2 only; nothing here knows the simulator.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..interface import RGBDFrame
from .planes import PlaneFrame, block_cloud, depth_sigma, ransac_plane, rectify

FACE_Z = (0.15, 0.86)  # m above the floor: the fronts, under the worktop
# A kitchen's standard heights (EN 1116: a worktop at 0.9 m) are the robot's prior: a front
# whose handle is pointed at above the worktop is a wall cabinet's, whose face is searched for
# between the worktop and the ceiling, clear of the base units' face 0.25 m nearer.
WORKTOP_Z = 0.9  # m
WALL_FACE_Z = (1.0, 2.3)  # m above the floor: the wall cabinets' fronts


def face_band(p_near) -> tuple[float, float]:
    """The heights (m, world z) a front's face is searched in: ``WALL_FACE_Z`` for a point
    (the hint, a handle) above the worktop, else ``FACE_Z``."""
    return WALL_FACE_Z if p_near is not None and float(np.asarray(p_near)[2]) > WORKTOP_Z else FACE_Z
HANDLE_D = (0.022, 0.065)  # m in front of the face: a bar's near surface (and its posts)
BAR_RADIUS = 0.0095  # m, the bars' radius the grasp point is measured from (a 19 mm bar)
GRID = 0.005  # m, the handle grid on the face
SEAM_RES = 0.002  # m a pixel of the rectified front


@dataclass(frozen=True, eq=False)
class FrontEstimate:
    """A cabinet front and its handle, as measured (world frame, m).

    ``p_handle``: the middle of the bar's axis; ``bar_dir``: unit along the bar (the face's
    ``right``); ``length``: the bar's; ``normal``: the face's, towards the camera (out of
    the cabinet); ``kind``: ``"drawer"`` or ``"cabinet_door"`` (None when the front's
    seams were not both found); ``p_hinge``: a door's hinge axis at the handle's height;
    ``front_s``: the front's edges along ``bar_dir`` (m, relative to the handle's middle,
    left < 0 < right, None where no seam was found); ``face_inliers``: the face plane's
    support (depth blocks)."""

    p_handle: np.ndarray
    bar_dir: np.ndarray
    length: float
    normal: np.ndarray
    kind: str | None
    p_hinge: np.ndarray | None
    front_s: tuple
    face_inliers: int

    @property
    def width(self) -> float | None:
        lo, hi = self.front_s
        return None if lo is None or hi is None else hi - lo


def find_face(frame: RGBDFrame, rng: np.random.Generator | None = None, near: np.ndarray | None = None,
              within: float | None = None, exclude: np.ndarray | None = None,
              band: tuple[float, float] = FACE_Z) -> tuple[PlaneFrame, int] | None:
    """The counter's face: the vertical plane through most depth blocks at front heights
    (``band``, m; ``near``, ``within``: of the blocks within ``within`` m of the world point
    ``near``, horizontally; ``exclude``: a mask of the block cloud's points to leave out)."""
    found = _face_fit(frame, rng, near, within, exclude, band)
    return None if found is None else found[:2]


def _face_fit(frame, rng, near, within, exclude, band=FACE_Z):
    cloud = block_cloud(frame)
    p = cloud.p_world
    keep = (p[:, 2] > band[0]) & (p[:, 2] < band[1])
    if near is not None and within is not None:
        keep &= np.linalg.norm(p[:, :2] - np.asarray(near, dtype=float)[:2], axis=1) < within
    if exclude is not None:
        keep &= ~exclude
    if keep.sum() < 30:
        return None
    pts, z = p[keep], cloud.z[keep]
    fit = ransac_plane(pts, np.maximum(2.5 * depth_sigma(z) / np.sqrt(64) + 0.006, 0.008), iterations=150,
                       rng=rng or np.random.default_rng(0), vertical=True)
    if fit is None:
        return None
    c, n, inliers = fit
    if inliers.sum() < 30:
        return None
    used = np.zeros(len(p), bool)
    used[np.nonzero(keep)[0][inliers]] = True
    return PlaneFrame.from_plane(c, n, frame.T_world_camera[:3, 3]), int(inliers.sum()), used


def find_handles(frame: RGBDFrame, face: PlaneFrame, min_length: float = 0.06,
                 band: tuple[float, float] = FACE_Z) -> list[tuple[np.ndarray, float, float]]:
    """Horizontal bars standing off ``face`` at ``band`` heights (m), ``min_length`` m long or
    more (and at most 0.35 m): ``(p_middle_world, length, height_extent)``."""
    v, u = np.nonzero(frame.depth > 0)
    pts_cam = frame.intrinsics.backproject(u, v, frame.depth[v, u])
    T = frame.T_world_camera
    pts = pts_cam @ T[:3, :3].T + T[:3, 3]
    q = face.to_plane(pts)
    sel = (q[:, 2] > HANDLE_D[0]) & (q[:, 2] < HANDLE_D[1]) & (pts[:, 2] > band[0]) & (pts[:, 2] < band[1])
    q = q[sel]
    if len(q) < 20:
        return []
    s0, z0 = q[:, 0].min(), q[:, 1].min()
    cols = ((q[:, 0] - s0) / GRID).astype(int)
    rows = ((q[:, 1] - z0) / GRID).astype(int)
    grid = np.zeros((rows.max() + 1, cols.max() + 1), np.uint8)
    np.add.at(grid, (rows, cols), 1)
    mask = (grid >= 1).astype(np.uint8)
    mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    out = []
    for k in range(1, n):
        x, y, w, h, area = stats[k]
        length, tall = w * GRID, h * GRID
        if not (min_length <= length <= 0.35 and tall <= 0.05 and area >= 8):
            continue
        inside = labels[rows, cols] == k
        qk = q[inside]
        # The bar's near surface is the component's nearest points (the posts stand behind it).
        d_bar = float(np.percentile(qk[:, 2], 80))
        bar = qk[qk[:, 2] > d_bar - 0.008]
        s_mid = 0.5 * (qk[:, 0].min() + qk[:, 0].max())
        z_mid = float(np.median(bar[:, 1]))
        p_mid = face.to_world(s_mid, z_mid, d_bar - BAR_RADIUS)
        out.append((np.asarray(p_mid, dtype=float), float(qk[:, 0].max() - qk[:, 0].min()), float(tall)))
    return out


def _seams(frame: RGBDFrame, face: PlaneFrame, s_mid: float, z_row: float, reach: float = 0.7) -> tuple:
    """The first vertical seam left and right of ``s_mid`` along the face's row ``z_row``:
    ``(s_left, s_right)`` (m, plane coordinates; None where not found)."""
    band = 0.012
    img, ok, _ = rectify(frame, face, s_mid - reach, s_mid + reach, z_row - band, z_row + band, SEAM_RES)
    lab = cv2.cvtColor(img, cv2.COLOR_RGB2LAB).astype(np.float32)
    prof = lab.mean(axis=0)  # (W, 3): the band's mean colour per column
    valid = ok.all(axis=0)
    c0 = int(round(reach / SEAM_RES))
    ref = np.median(prof[max(0, c0 - 15): c0 + 16], axis=0)
    dist = np.linalg.norm(prof - ref, axis=1)
    # A seam: at least two columns (4 mm) far from the front's colour, mostly darker.
    far = (dist > 25.0) & (prof[:, 0] < ref[0] - 15.0)

    def scan(step):
        c = c0
        run = 0
        while 0 <= c < len(far):
            if not valid[c]:
                return None
            run = run + 1 if far[c] else 0
            if run >= 2:
                return s_mid - reach + (c - step * 0.5) * SEAM_RES
            c += step
        return None

    return scan(-1), scan(+1)


def _outline(frame: RGBDFrame, face: PlaneFrame, s_mid: float, z_row: float, reach: float = 0.7,
             on_face: float = 0.012, gap: float = 0.012) -> tuple:
    """The edges of a front that stands alone (a box's lid): along the face's row ``z_row``,
    the last depth pixels on the face's plane (within ``on_face`` m) left and right of
    ``s_mid`` before a gap of ``gap`` m without any: ``(s_left, s_right)`` (m, plane
    coordinates; None where the face runs on to the image's border or beyond ``reach``)."""
    band = 0.012
    v, u = np.nonzero(frame.depth > 0)
    pts_cam = frame.intrinsics.backproject(u, v, frame.depth[v, u])
    T = frame.T_world_camera
    q = face.to_plane(pts_cam @ T[:3, :3].T + T[:3, 3])
    row = np.abs(q[:, 1] - z_row) < band
    seen = q[row, 0]  # every pixel of the row, on the face or not: where the image covers the row
    on = np.sort(q[row & (np.abs(q[:, 2]) < on_face), 0])
    if len(on) == 0 or len(seen) == 0:
        return None, None
    # The image's own extent along the row: a face running to it has no edge in view.
    lo_seen, hi_seen = float(seen.min()), float(seen.max())

    def scan(side):
        run = on[on >= s_mid] if side > 0 else on[on <= s_mid][::-1]
        if len(run) == 0:
            return None
        steps = np.abs(np.diff(run))
        breaks = np.nonzero(steps > gap)[0]
        edge = float(run[breaks[0]] if len(breaks) else run[-1])
        if abs(edge - s_mid) > reach or (side > 0 and edge > hi_seen - gap) or (side < 0 and edge < lo_seen + gap):
            return None
        return edge

    return scan(-1), scan(+1)


def estimate_front(frame: RGBDFrame, hint_world: np.ndarray | None = None, max_hint_m: float = 0.15,
                   face_within: float | None = None, min_handle: float = 0.06, edges: str = "seams",
                   faces: int = 1) -> FrontEstimate | None:
    """The front whose handle is nearest ``hint_world`` (a rough pointer to the mission's
    target: within ``max_hint_m``), or nearest the image's centre without one.

    ``face_within``: fit the face to the depth within that many m of the hint only (a small
    front on its own: a box's lid, not the wall behind it); ``faces``: the planes to try in
    turn, each fitted to what the ones before left, until one has a handle near the hint;
    ``min_handle``: the shortest bar (m); ``edges``: how the front's sides are found
    (:func:`classify_front`)."""
    hint = None if hint_world is None else np.asarray(hint_world, dtype=float)
    band = face_band(hint)
    exclude = None
    for _ in range(max(1, faces)):
        found = _face_fit(frame, None, hint if face_within else None, face_within, exclude, band)
        if found is None:
            return None
        face, support, used = found
        exclude = used if exclude is None else exclude | used
        handles = find_handles(frame, face, min_length=min_handle, band=band)
        if not handles:
            continue
        if hint is not None:
            dist = [float(np.linalg.norm(h[0] - hint)) for h in handles]
            k = int(np.argmin(dist))
            if dist[k] > max_hint_m:
                continue
        else:
            T = frame.T_world_camera
            ahead = [float(np.linalg.norm(np.cross(h[0] - T[:3, 3], T[:3, 2]))) for h in handles]
            k = int(np.argmin(ahead))
        p, length, _ = handles[k]
        kind, hinge, rel = classify_front(frame, face, p, edges=edges)
        return FrontEstimate(p_handle=p, bar_dir=face.right.copy(), length=length, normal=face.normal.copy(),
                             kind=kind, p_hinge=hinge, front_s=rel, face_inliers=support)
    return None


def classify_front(frame: RGBDFrame, face: PlaneFrame | None, p_handle: np.ndarray, edges: str = "seams",
                   face_within: float | None = None) -> tuple:
    """``(kind, p_hinge, front_s)`` of the front whose handle's middle is ``p_handle`` (world),
    from its vertical sides in ``frame`` (``face``: the counter's face, found in ``frame``
    when None, within ``face_within`` m of the handle where given); kind None when a side
    is not in view. ``edges="seams"``: the sides are the seams between fronts in a row
    (colour); ``"outline"``: where the face's depth ends (a front on its own, a box's lid)."""
    if edges not in ("seams", "outline"):
        raise ValueError(f"edges must be 'seams' or 'outline', got {edges!r}")
    if face is None:
        found = find_face(frame, near=p_handle if face_within else None, within=face_within, band=face_band(p_handle))
        if found is None:
            return None, None, (None, None)
        face = found[0]
    s_mid, z_mid, _ = face.to_plane(np.asarray(p_handle, dtype=float))
    left, right = (_seams if edges == "seams" else _outline)(frame, face, float(s_mid), float(z_mid) - 0.03)
    rel = (None if left is None else left - s_mid, None if right is None else right - s_mid)
    kind, hinge = None, None
    if left is not None and right is not None:
        w = right - left
        off = (s_mid - 0.5 * (left + right)) / max(w, 1e-6)  # -0.5 (at the left seam) .. 0.5
        if abs(off) < 0.15:
            kind = "drawer"
        else:
            kind = "cabinet_door"
            s_hinge = left if off > 0 else right  # the edge far from the handle
            hinge = np.asarray(face.to_world(s_hinge, z_mid, 0.0), dtype=float)
    return kind, hinge, rel


def fuse_fronts(estimates: list[FrontEstimate]) -> FrontEstimate | None:
    """The median of several frames' estimates of one front (its kind by majority)."""
    good = [e for e in estimates if e is not None]
    if not good:
        return None
    p = np.median([e.p_handle for e in good], axis=0)
    near = [e for e in good if np.linalg.norm(e.p_handle - p) < 0.03] or good
    kinds = [e.kind for e in near if e.kind is not None]
    kind = max(set(kinds), key=kinds.count) if kinds else None
    n = np.mean([e.normal for e in near], axis=0)
    n /= np.linalg.norm(n)
    hinges = [e.p_hinge for e in near if e.kind == kind and e.p_hinge is not None]
    hinge = np.median(hinges, axis=0) if kind == "cabinet_door" and hinges else None
    edges = [e.front_s for e in near if e.kind == kind]
    lo = [s[0] for s in edges if s[0] is not None]
    hi = [s[1] for s in edges if s[1] is not None]
    return FrontEstimate(p_handle=np.median([e.p_handle for e in near], axis=0), bar_dir=near[0].bar_dir, length=float(
        np.median([e.length for e in near])), normal=n, kind=kind, p_hinge=hinge,
        front_s=(float(np.median(lo)) if lo else None, float(np.median(hi)) if hi else None),
        face_inliers=int(np.median([e.face_inliers for e in near])))
