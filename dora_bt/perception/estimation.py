"""3-D door and handle estimation from one RGB-D frame and a 2-D detection.

The thesis read depth at the bounding box's corners (§3.3), which lie on the wall or
beyond the leaf's edge, and was off by ~0.3 m sideways and 0.2 m in depth. Here depth is
used only where it is good, for the *plane*; the *extent* comes from colour:

1. **Plane.** The leaf's face is fitted to the depth inside the (eroded) detection as
   inverse depth, linear in the normalised image coordinates: with the sensor's
   ``sigma_z = depth_sigma_k z^2`` (RealSense-like) the inverse depth's noise is the
   constant ``depth_sigma_k``, so ordinary least squares is the maximum-likelihood fit
   (a 3-D point fit is biased at oblique views, by 4 deg at 30 deg and 3 m: the noise
   runs along the rays). RANSAC on 8x8-pixel block means, then least squares on
   every 4th pixel within 3 sigma.
2. **Rectification.** The RGB image is warped onto that plane (a homography) in metric
   coordinates ``(s, z)``: ``s`` along the leaf to the image's right, ``z`` up. The door
   is an axis-aligned rectangle there whatever the viewing angle.
3. **Edges.** Column profiles (median colour over the rows of the leaf) give the two
   vertical edges as the innermost colour steps, sub-pixel; a row profile gives the
   top. An edge the camera sees from beyond it (sideways) shows the trim's front corner,
   ``casing_depth`` plus the leaf's recess in front of the leaf; that is corrected for.
   The leaf's bottom is rarely in view: the floor (``floor_z``) stands in for it.
4. **Side.** The wall beside the casing is measured along the leaf's normal: a leaf
   flush with the wall opens towards the viewer (pull); one recessed behind the wall
   face by more than ``recess_threshold`` opens away (push: its robot-side face lies
   the wall's thickness minus the leaf's behind the wall face). Close up, where the
   wall beyond the casing is out of view, the front of what stands right beside the
   leaf's edges (the casing's face, or a recessed leaf's jamb) stands in for it.
5. **Handle and hinge.** From afar the lever is the thin horizontal blob inside the
   leaf at handle height whose colour differs from the leaf above and below it; the
   hinge is the vertical edge farther from it (thesis §3.3.6), and the lever points
   towards the hinge. Close up, :func:`estimate_handle` measures the lever in depth.

Frames: everything returned is in the world frame (z up, metres). ``s``/``z``/``d`` are
the plane frame of :class:`PlaneFrame` (``d`` towards the camera).

numpy and cv2 only (no simulator imports): perception sees RGB, depth, intrinsics and
``T_world_camera``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from ..errors import InvalidSpec
from ..interface import RGBDFrame
from .detection import Detection2D, Detector
from .geometric import GeometricDoorDetector
from .planes import BLOCK, DEPTH_SIGMA_K, Z_UP, PlaneFrame, block_cloud, depth_sigma, rectify
# Re-exported: these were defined here before the planes moved to .planes.
from .planes import BlockCloud as BlockCloud
from .planes import fit_plane_lsq as fit_plane_lsq
from .planes import ransac_plane as ransac_plane


# --------------------------------------------------------------------------------------
# Results


def _vec(value, shape, owner: str, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != shape or not np.all(np.isfinite(arr)):
        raise InvalidSpec(owner, name, getattr(arr, "shape", value), f"a finite array of shape {shape}")
    return arr


def _unit(value, owner: str, name: str) -> np.ndarray:
    arr = _vec(value, (3,), owner, name)
    if abs(np.linalg.norm(arr) - 1.0) > 1e-6:
        raise InvalidSpec(owner, name, arr.tolist(), "a unit vector")
    return arr


def _conf(value, owner: str, name: str) -> float:
    if not 0.0 <= float(value) <= 1.0:
        raise InvalidSpec(owner, name, value, "a confidence in [0, 1]")
    return float(value)


@dataclass(frozen=True, eq=False)
class HandleEstimate:
    """A lever handle (world frame, m).

    ``grasp_point``: the middle of the lever bar's axis (where DoorTruth's
    ``handle_point`` is); ``lever_direction``: unit vector along the bar from the spindle
    to the free end (towards the hinge); ``length``: the bar's visible length;
    ``standoff``: the bar axis's distance in front of the leaf face; ``confidence`` in
    [0, 1].
    """

    grasp_point: np.ndarray
    lever_direction: np.ndarray
    length: float
    standoff: float
    confidence: float

    def __post_init__(self):
        object.__setattr__(self, "grasp_point", _vec(self.grasp_point, (3,), "HandleEstimate", "grasp_point"))
        object.__setattr__(self, "lever_direction", _unit(self.lever_direction, "HandleEstimate", "lever_direction"))
        if not 0.0 < self.length < 1.0:
            raise InvalidSpec("HandleEstimate", "length", self.length, "in (0, 1) m")
        if not -0.05 <= self.standoff <= 0.3:
            raise InvalidSpec("HandleEstimate", "standoff", self.standoff, "in [-0.05, 0.3] m")
        object.__setattr__(self, "confidence", _conf(self.confidence, "HandleEstimate", "confidence"))


@dataclass(frozen=True, eq=False)
class DoorEstimate:
    """A closed door measured from one side (world frame, m; confidences in [0, 1]).

    ``center``: centre of the leaf's face on the camera's side (DoorTruth's ``center``).
    ``normal``: unit, horizontal-ish, towards the side the door opens to when
    ``opens_towards_viewer`` is known (towards the camera for a pull door, away for a
    push door); the measured face normal always points at the camera
    (:attr:`normal_to_viewer`). ``width``/``height``: the leaf's; ``height_measured`` is
    False where the top edge was not in view (then ``height`` is the prior and ``center``
    sits at half of it). ``edges``: (2, 3) points at the leaf's mid-height on its
    vertical edges, the viewer's left edge first. ``hinge_index``: 0 or 1, which of
    ``edges`` is the hinge edge (the one farther from the handle), None if no handle
    was found. ``hinge_side``: 'left'/'right' as :class:`DoorSpec` defines it (seen from
    the side the door opens towards; None too where that side is unknown). ``hinge_point``: a point of the hinge axis at
    handle height on the opening-side face of the leaf (for a push door that face is
    the far one: the camera's face plus ``thickness_prior`` along ``normal``).
    ``hinge_axis`` is the axis direction (up). ``handle``: the lever as seen from here
    (coarse at a distance: use :func:`estimate_handle` close up). ``touches_border``:
    the leaf reaches the image's left or right border, so a vertical edge may be missing.
    """

    center: np.ndarray
    normal: np.ndarray
    width: float
    height: float
    edges: np.ndarray
    opens_towards_viewer: bool | None
    hinge_index: int | None
    hinge_side: str | None
    hinge_point: np.ndarray | None
    handle: HandleEstimate | None
    height_measured: bool = True
    touches_border: bool = False
    recess: float = 0.0
    center_confidence: float = 1.0
    normal_confidence: float = 1.0
    width_confidence: float = 1.0
    height_confidence: float = 1.0
    opens_confidence: float = 0.0
    hinge_confidence: float = 0.0
    detection_score: float = 1.0
    camera_position: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    hinge_axis: np.ndarray = field(default_factory=lambda: Z_UP.copy())

    def __post_init__(self):
        o = "DoorEstimate"
        object.__setattr__(self, "center", _vec(self.center, (3,), o, "center"))
        object.__setattr__(self, "normal", _unit(self.normal, o, "normal"))
        object.__setattr__(self, "edges", _vec(self.edges, (2, 3), o, "edges"))
        object.__setattr__(self, "hinge_axis", _unit(self.hinge_axis, o, "hinge_axis"))
        object.__setattr__(self, "camera_position", np.asarray(self.camera_position, dtype=float))
        if not 0.2 < self.width < 3.0:
            raise InvalidSpec(o, "width", self.width, "in (0.2, 3) m")
        if not 0.2 < self.height < 4.0:
            raise InvalidSpec(o, "height", self.height, "in (0.2, 4) m")
        if self.hinge_index not in (None, 0, 1):
            raise InvalidSpec(o, "hinge_index", self.hinge_index, "0, 1 or None")
        if self.hinge_side not in (None, "left", "right"):
            raise InvalidSpec(o, "hinge_side", self.hinge_side, "'left', 'right' or None")
        if self.hinge_point is not None:
            object.__setattr__(self, "hinge_point", _vec(self.hinge_point, (3,), o, "hinge_point"))
        if self.opens_towards_viewer not in (None, True, False):
            raise InvalidSpec(o, "opens_towards_viewer", self.opens_towards_viewer, "True, False or None")
        for name in (
            "center_confidence", "normal_confidence", "width_confidence", "height_confidence",
            "opens_confidence", "hinge_confidence", "detection_score",
        ):
            object.__setattr__(self, name, _conf(getattr(self, name), o, name))

    @property
    def normal_to_viewer(self) -> np.ndarray:
        """Unit normal of the measured face, pointing at the camera's side."""
        return -self.normal if self.opens_towards_viewer is False else self.normal.copy()

    @property
    def opens(self) -> str | None:
        """'pull' (towards the viewer), 'push' or None."""
        return None if self.opens_towards_viewer is None else ("pull" if self.opens_towards_viewer else "push")

    @property
    def hinge_edge(self) -> np.ndarray | None:
        return None if self.hinge_index is None else self.edges[self.hinge_index]

    @property
    def latch_edge(self) -> np.ndarray | None:
        return None if self.hinge_index is None else self.edges[1 - self.hinge_index]


# --------------------------------------------------------------------------------------
# Colour profiles (the planes' helpers are in .planes)


def to_lab(rgb: np.ndarray) -> np.ndarray:
    """Lab (float32, L in 0-100 and a, b roughly +-100) of RGB in 0-255, shape (..., 3)."""
    a = np.asarray(rgb, dtype=np.float32) * (1.0 / 255.0)
    return cv2.cvtColor(a.reshape(1, -1, 3), cv2.COLOR_RGB2Lab).reshape(a.shape)


def first_step(profile: np.ndarray, start: int, stop: int, min_step: float, lag: int = 3) -> tuple[float, float] | None:
    """The first colour step scanning ``profile`` (N, C) from index ``start`` towards
    ``stop``: the first sample that differs by more than ``min_step`` from the one
    ``lag`` samples back (smooth shading changes far less than that over a few pixels).
    The step's position is where the colour distance from the last clean sample crosses
    half of its value one sample past the step (sub-pixel: the boundary of a mixed
    pixel). Returns (index, step size) or None."""
    n = len(profile)
    step = 1 if stop > start else -1
    idx = np.arange(start + lag * step, stop, step)
    idx = idx[(idx >= 0) & (idx < n) & (idx + step >= 0) & (idx + step < n) & (idx - 2 * step >= 0) & (idx - 2 * step < n)]
    if len(idx) == 0:
        return None
    jump = np.linalg.norm(profile[idx] - profile[idx - lag * step], axis=1)
    hit = np.nonzero(jump > min_step)[0]
    if len(hit) == 0:
        return None
    i = int(idx[hit[0]])
    ref = profile[i - 2 * step]
    d_prev, d_i, d_next = (float(np.linalg.norm(profile[j] - ref)) for j in (i - step, i, i + step))
    level = 0.5 * max(d_i, d_next)
    if d_i >= level:  # the crossing lies between i - step and i
        t = (level - d_prev) / max(d_i - d_prev, 1e-9)
        pos = (i - step) + step * float(np.clip(t, 0.0, 1.0))
    else:  # between i and i + step
        t = (level - d_i) / max(d_next - d_i, 1e-9)
        pos = i + step * float(np.clip(t, 0.0, 1.0))
    return float(pos), max(d_i, d_next)


# --------------------------------------------------------------------------------------
# Door estimation


@dataclass(frozen=True)
class EstimatorConfig:
    """Tuning of :func:`estimate_door_from_detection` (lengths in m).

    ``height_prior``/``thickness_prior``: used where the top edge is out of view / for
    a push door's far face. ``floor_z``: world height of the floor (the leaf's bottom
    when it is out of view). ``casing_depth``: how far the trim stands off the wall (the
    occluding corner of an edge seen from beyond it) and ``casing_width`` its width (close
    up, where the wall beside it is out of view, the casing's face stands in for the
    wall's). ``recess_threshold``: a leaf this far behind the wall face is taken to open
    away from the viewer.
    """

    depth_sigma_k: float = DEPTH_SIGMA_K
    height_prior: float = 2.05
    thickness_prior: float = 0.04
    floor_z: float = 0.0
    casing_depth: float = 0.015
    casing_width: float = 0.07
    recess_threshold: float = 0.035
    min_step: float = 2.0  # Lab units per rectified pixel
    handle_zone: tuple[float, float] = (0.75, 1.3)
    standoff_prior: float = 0.06


def _region_mask(det: Detection2D, shape: tuple[int, int]) -> np.ndarray:
    h, w = shape
    if det.mask is not None and det.mask.shape == shape and det.mask.any():
        m = det.mask.astype(np.uint8)
        bw, bh = det.x1 - det.x0, det.y1 - det.y0
        k = max(3, int(0.08 * min(bw, bh)) | 1)
        return cv2.erode(m, np.ones((k, k), np.uint8)).astype(bool)
    m = np.zeros(shape, bool)
    mx, my = 0.15 * (det.x1 - det.x0), 0.1 * (det.y1 - det.y0)
    m[int(det.y0 + my) : int(np.ceil(det.y1 - my)), int(det.x0 + mx) : int(np.ceil(det.x1 - mx))] = True
    return m


def _fit_inverse_depth(xy: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Least squares ``w = a x + b y + c`` (w = 1/z, (x, y) = normalised image coords),
    by the 3x3 normal equations (centred, so they are well conditioned)."""
    m = xy.mean(0)
    X = xy - m
    wm = w.mean()
    ab = np.linalg.solve(X.T @ X + 1e-12 * np.eye(2), X.T @ (w - wm))
    return np.array([ab[0], ab[1], wm - m @ ab])


def fit_leaf_plane(
    frame: RGBDFrame, region: np.ndarray, k: float = DEPTH_SIGMA_K, rng=None, stride: int = 4, max_samples: int | None = None
):
    """The leaf's plane from depth inside ``region`` (H, W bool), or None.

    A plane ``n . p = d`` in the optical frame has inverse depth linear in the
    normalised image coordinates: ``1/z = (n . (x, y, 1)) / d``. With the sensor's
    ``sigma_z = k z^2`` the inverse depth's noise is the constant ``k``, so ordinary least
    squares on ``1/z`` is the maximum-likelihood fit (fitting 3-D points instead is
    biased at oblique views: the noise runs along the rays, not the normal). RANSAC on
    8x8 block means (noise k/8; hypotheses scored on at most 1500 of them where there
    are over 2500), then least squares on every ``stride``-th pixel inside +-3k (a
    coarser stride where that would be more than ``max_samples`` pixels). Returns
    (world point, world normal towards the camera, inlier fraction).
    """
    K = frame.intrinsics
    cloud = block_cloud(frame)
    gh, gw = cloud.shape
    small = cv2.resize(region.astype(np.uint8), (gw, gh), interpolation=cv2.INTER_NEAREST).astype(bool)
    sel = small[cloud.ij[:, 0], cloud.ij[:, 1]] & (cloud.frac > 0.9)
    if sel.sum() < 20:
        return None
    bi, bj = cloud.ij[sel, 0], cloud.ij[sel, 1]
    bxy = np.stack([(bj * BLOCK + (BLOCK - 1) / 2 - K.cx) / K.fx, (bi * BLOCK + (BLOCK - 1) / 2 - K.cy) / K.fy], 1)
    bw = 1.0 / cloud.z[sel]
    rng = rng or np.random.default_rng(1)
    n_b = len(bw)
    idx = rng.integers(0, n_b, size=(100, 3))
    A = np.concatenate([bxy[idx], np.ones((100, 3, 1))], axis=2)  # (K, 3, 3)
    det = np.linalg.det(A)
    good = np.abs(det) > 1e-9
    if not good.any():
        return None
    coefs = np.linalg.solve(A[good], bw[idx[good]][..., None])[..., 0]  # (K, 3)
    # A leaf filling the view (close up) has 4000 blocks: score on 1500 of them, then.
    sub = rng.choice(n_b, 1500, replace=False) if n_b > 2500 else slice(None)
    pred = bxy[sub] @ coefs[:, :2].T + coefs[:, 2]
    tol_b = 3.0 * k / BLOCK + 0.002
    counts = (np.abs(pred - bw[sub, None]) < tol_b).sum(0)
    coef = coefs[int(np.argmax(counts))]
    inl = np.abs(bxy @ coef[:2] + coef[2] - bw) < tol_b
    if inl.sum() < 10:
        return None
    coef = _fit_inverse_depth(bxy[inl], bw[inl])
    if max_samples is not None:  # a coarser stride where the region is big (close up)
        stride = max(stride, int(np.ceil(np.sqrt(np.count_nonzero(region) / max_samples))))
    d = frame.depth[::stride, ::stride]
    ok = (d > 0) & region[::stride, ::stride]
    v, u = np.nonzero(ok)
    xy = np.stack([(u * stride - K.cx) / K.fx, (v * stride - K.cy) / K.fy], 1)
    w = 1.0 / d[v, u]
    if len(w) < 50:
        return None
    for _ in range(2):
        inl = np.abs(xy @ coef[:2] + coef[2] - w) < 3.0 * k
        coef = _fit_inverse_depth(xy[inl], w[inl])
    norm = np.linalg.norm(coef)
    n_cam, dist = coef / norm, 1.0 / norm  # n . p = dist, n pointing away from the camera
    T = frame.T_world_camera
    n_world = -(T[:3, :3] @ n_cam)
    p_world = T[:3, :3] @ (n_cam * dist) + T[:3, 3]
    return p_world, n_world, float(inl.mean())


def estimate_door_from_detection(
    frame: RGBDFrame, det: Detection2D, config: EstimatorConfig = EstimatorConfig()
) -> DoorEstimate | None:
    """Measure the door of ``det`` in ``frame`` (see the module docstring), or None
    where its plane or edges cannot be found."""
    K = frame.intrinsics
    region = _region_mask(det, frame.depth.shape)
    fit = fit_leaf_plane(frame, region, config.depth_sigma_k, max_samples=12000)
    if fit is None:
        return None
    c, n, inlier_frac = fit
    if abs(n[2]) > 0.2:  # far from vertical: not a door leaf
        return None
    cam = frame.T_world_camera[:3, 3]
    pf = PlaneFrame.from_plane(c, n, cam)
    D_cam = float(np.dot(cam - pf.origin, pf.normal))
    s_cam = float(np.dot(cam - pf.origin, pf.right))
    fz = config.floor_z

    # The detection's extent on the plane.
    bu = np.array([det.x0, det.x1, det.x1, det.x0]) - 0.5
    bv = np.array([det.y0, det.y0, det.y1, det.y1]) - 0.5
    sz = pf.intersect_pixels(frame, bu, bv)
    if not np.all(np.isfinite(sz)):
        return None
    s_lo, s_hi = float(sz[:, 0].min()), float(sz[:, 0].max())
    z_lo, z_hi = float(sz[:, 1].min()), float(sz[:, 1].max())
    if not 0.2 < s_hi - s_lo < 3.0:
        return None
    res = float(np.clip(D_cam / K.fx, 0.002, 0.006))  # about one image pixel

    # Vertical edges: a strip fine in s, coarse in z, over the leaf's middle heights.
    band_top = min(z_hi - 0.1, fz + 1.9)
    band_bot = max(z_lo + 0.1, fz + 0.15)
    if band_top - band_bot < 0.2:
        return None
    S0, S1 = s_lo - 0.15, s_hi + 0.15
    strip, ok, _ = rectify(frame, pf, S0, S1, band_bot, band_top, (res, 0.02))
    prof = to_lab(np.median(strip, axis=0))  # median colour of each column, then Lab
    col_ok = ok.mean(0) > 0.9
    s_of = lambda c_: S0 + c_ * res
    col = lambda s_: int(round((s_ - S0) / res))
    c_mid = col((s_lo + s_hi) / 2)
    left = first_step(prof, c_mid, max(col(s_lo - 0.12), 1), config.min_step)
    right = first_step(prof, c_mid, min(col(s_hi + 0.12), len(prof) - 2), config.min_step)
    if left is None or right is None:
        return None
    (cl, gl), (cr, gr) = left, right
    # A step where the image ends is the border, not the leaf's edge.
    border_l = not col_ok[max(int(cl) - 3, 0)]
    border_r = not col_ok[min(int(cr) + 3, len(col_ok) - 1)]
    sL, sR = s_of(cl), s_of(cr)

    # Recess of the leaf behind the wall face: the wall beside the casing (block means).
    cloud = block_cloud(frame)
    q = pf.to_plane(cloud.p_world)
    ring = (
        (q[:, 1] > fz + 0.3) & (q[:, 1] < fz + 1.8) & (np.abs(q[:, 2]) < 0.25) & (cloud.frac > 0.9)
        & (((q[:, 0] < sL - 0.12) & (q[:, 0] > sL - 0.6)) | ((q[:, 0] > sR + 0.12) & (q[:, 0] < sR + 0.6)))
    )
    opens_towards, opens_conf, recess = None, 0.0, 0.0
    if ring.sum() >= 8:
        recess = float(np.median(q[ring, 2]))
    elif 0.5 * BLOCK * D_cam / K.fx <= 0.012:
        # Close up the wall beyond the casing may be out of view. What stands beside the
        # leaf's edge then tells: the casing's face (``casing_depth`` off the wall) or,
        # beside a recessed leaf seen from within its opening, the jamb's face running
        # from the leaf out to the casing. The front of it (90th percentile) is the wall
        # face plus ``casing_depth``, or as near it as is in view.
        beside = (
            (q[:, 1] > fz + 0.3) & (q[:, 1] < fz + 1.8) & (np.abs(q[:, 2]) < 0.25) & (cloud.frac > 0.9)
            & (((q[:, 0] > sL - config.casing_width) & (q[:, 0] < sL - 0.002))
               | ((q[:, 0] > sR + 0.002) & (q[:, 0] < sR + config.casing_width)))
        )
        if beside.sum() >= 8:
            recess = float(np.percentile(q[beside, 2], 90)) - config.casing_depth
            ring = beside
    if ring.sum() >= 8:
        opens_towards = bool(recess < config.recess_threshold)
        opens_conf = float(np.clip(abs(recess - config.recess_threshold) / config.recess_threshold, 0.0, 1.0))

    # An edge seen from beyond it (sideways) shows the trim's front corner instead.
    occ = max(recess, 0.0) + config.casing_depth
    if s_cam > sR and D_cam > occ:
        sR -= (sR - s_cam) * occ / D_cam
    if s_cam < sL and D_cam > occ:
        sL -= (sL - s_cam) * occ / D_cam
    width = sR - sL
    if not 0.3 < width < 2.0:
        return None

    # Top edge: a strip fine in z, coarse in s, over the leaf's middle columns.
    height_measured = False
    z_top = fz + config.height_prior - 0.005
    if z_hi > fz + 1.75:
        Zt0, Zt1 = fz + 1.6, min(z_hi + 0.15, fz + 2.8)
        m = 0.2 * width
        tstrip, tok, _ = rectify(frame, pf, sL + m, sR - m, Zt0, Zt1, (0.02, res))
        rprof = to_lab(np.median(tstrip, axis=1))
        row_ok = tok.mean(1) > 0.9
        top = first_step(rprof, len(rprof) - 1, 0, config.min_step)
        if top is not None and row_ok[max(int(top[0]) - 3, 0)]:
            z_top = Zt1 - top[0] * res
            height_measured = True
    z_bot = fz + 0.005  # the leaf stands on the floor (its bottom is rarely in view)
    height = z_top - z_bot + 0.01
    z_mid = (z_top + z_bot) / 2
    center = pf.to_world((sL + sR) / 2, z_mid)
    edges = pf.to_world(np.array([sL, sR]), np.array([z_mid, z_mid]))
    n_open = pf.normal if opens_towards is not False else -pf.normal

    # Handle: a compact blob at handle height whose colour is not the leaf's.
    blob = _find_handle_blob(frame, pf, sL, sR, res, config)
    if blob is None:  # a lever of the leaf's colour: look for it in depth
        blob = _find_handle_in_depth(frame, pf, sL, sR, config)
    hinge_index = hinge_side = hinge_point = handle = None
    hinge_conf = 0.0
    if blob is not None:
        s_h, z_h, length, blob_conf = blob
        hinge_index = 0 if s_h - sL > sR - s_h else 1
        asym = abs((s_h - sL) - (sR - s_h)) / width
        hinge_conf = float(np.clip(min(blob_conf, asym / 0.3), 0.0, 1.0))
        s_hinge = sL if hinge_index == 0 else sR
        d_face = 0.0 if opens_towards is not False else -config.thickness_prior
        hinge_point = pf.to_world(s_hinge, z_h, d_face)
        if opens_towards is not None:  # the side is named from the opening side: unknown without it
            hinge_side = "left" if np.dot(hinge_point - center, np.cross(n_open, Z_UP)) > 0 else "right"
        handle = HandleEstimate(
            grasp_point=pf.to_world(s_h, z_h, config.standoff_prior),  # standoff unseen from afar
            lever_direction=pf.right * (1.0 if s_hinge > s_h else -1.0),
            length=float(np.clip(length, 0.02, 0.5)),
            standoff=config.standoff_prior,
            confidence=float(0.3 * blob_conf),
        )

    touches = bool(det.x0 <= 1 or det.x1 >= K.width - 1 or border_l or border_r)
    edge_conf = float(np.clip(min(gl, gr) / 10.0, 0.0, 1.0)) * (0.3 if (border_l or border_r) else 1.0)
    return DoorEstimate(
        center=center,
        normal=n_open,
        width=float(width),
        height=float(height),
        edges=edges,
        opens_towards_viewer=opens_towards,
        hinge_index=hinge_index,
        hinge_side=hinge_side,
        hinge_point=hinge_point,
        handle=handle,
        height_measured=height_measured,
        touches_border=touches,
        recess=recess,
        center_confidence=float(edge_conf * (1.0 if height_measured else 0.6)),
        normal_confidence=float(np.clip(inlier_frac, 0.0, 1.0)),
        width_confidence=edge_conf,
        height_confidence=1.0 if height_measured else 0.0,
        opens_confidence=opens_conf,
        hinge_confidence=hinge_conf,
        detection_score=float(det.score),
        camera_position=cam.copy(),
        hinge_axis=pf.up,
    )


def _find_handle_blob(frame: RGBDFrame, pf: PlaneFrame, sL: float, sR: float, res: float, config: EstimatorConfig):
    """(s, z, length, confidence) of the lever seen as a colour blob on the leaf at
    handle height, or None.

    The lever is thin and horizontal: a pixel belongs to it if its colour differs from
    the leaf both ``reach`` above and below it (a vertical top-hat; the leaf's shading
    varies too slowly to do that)."""
    z0, z1 = config.handle_zone
    reach = 0.05
    k = max(2, int(round(reach / res)))
    S0, S1 = sL + 0.02, sR - 0.02
    img, ok, _ = rectify(frame, pf, S0, S1, z0 - k * res, z1 + k * res, res)
    if ok.mean() < 0.5:
        return None
    mid = img[k:-k]
    up = cv2.absdiff(mid, img[: -2 * k])
    down = cv2.absdiff(mid, img[2 * k :])
    # The largest channel difference, to the leaf above and to the leaf below; near the
    # image's top or bottom edge (a low lever seen close up), to the one of them in view.
    d_up = cv2.max(cv2.max(up[..., 0], up[..., 1]), up[..., 2])
    d_down = cv2.max(cv2.max(down[..., 0], down[..., 1]), down[..., 2])
    ok_up, ok_down = ok[: -2 * k], ok[2 * k :]
    dist = np.where(ok_up & ok_down, cv2.min(d_up, d_down), np.where(ok_up, d_up, d_down))
    ok = ok[k:-k] & (ok_up | ok_down)
    mask = ((dist > 12) & ok).astype(np.uint8)  # RGB units (0-255)
    n, lbl, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    best, best_score = None, 0.0
    for j in range(1, n):
        x, y, w, h, area = stats[j]
        wm, hm = w * res, h * res
        if wm < 0.04 or wm > 0.35 or hm > 0.08 or area * res * res < 2e-4:
            continue
        score = area * min(1.0, wm / max(hm, res) / 2)
        if score > best_score:
            best, best_score = j, score
    if best is None:
        return None
    x, y, w, h, area = stats[best]
    ys, _ = np.nonzero(lbl[y : y + h, x : x + w] == best)
    s_c = S0 + (x + (w - 1) / 2) * res
    z_c = z1 - (y + float(np.median(ys))) * res
    conf = float(np.clip(area * res * res / 0.002, 0.2, 1.0))
    return s_c, z_c, w * res, conf


def _find_handle_in_depth(frame: RGBDFrame, pf: PlaneFrame, sL: float, sR: float, config: EstimatorConfig):
    """(s, z, length, confidence) of the lever found as the most proud lever-sized patch
    of the leaf at handle height, or None: the distance in front of the leaf's plane
    along each ray, averaged over a box the size of part of a lever bar (1.5 x 8 cm; a
    dropout is left out, not read as 0), must exceed 3.5 cm and 4.5 times its noise."""
    K = frame.intrinsics
    T = frame.T_world_camera
    cam = T[:3, 3]
    z0, z1 = config.handle_zone
    corners = pf.to_world(np.array([sL, sR, sR, sL]), np.array([z1, z1, z0, z0]))
    p_cam = (corners - cam) @ T[:3, :3]
    if np.any(p_cam[:, 2] <= 0.1):
        return None
    uv = K.project(p_cam)
    u0, v0 = np.floor(np.clip(uv.min(0), 0, [K.width - 1, K.height - 1])).astype(int)
    u1, v1 = np.ceil(np.clip(uv.max(0), 0, [K.width, K.height])).astype(int)
    if u1 - u0 < 10 or v1 - v0 < 5:
        return None
    dist = float(np.median(p_cam[:, 2]))
    st = max(1, int(0.005 * K.fx / dist))  # a sample every 5 mm or so (close up the zone is big)
    depth = frame.depth[v0:v1:st, u0:u1:st]
    vv, uu = np.mgrid[v0:v1:st, u0:u1:st]
    rays = np.stack([(uu - K.cx) / K.fx, (vv - K.cy) / K.fy, np.ones(uu.shape)], -1)
    n_cam = T[:3, :3].T @ pf.normal
    z_plane = np.dot(pf.origin - cam, pf.normal) / (rays @ n_cam)
    ok = (depth > 0).astype(np.float32)
    proud = ((z_plane - depth) * ok).astype(np.float32)
    kh = max(3, int(round(0.015 * K.fy / dist / st)))
    kw = max(5, int(round(0.08 * K.fx / dist / st)))
    num = cv2.boxFilter(proud, -1, (kw, kh), normalize=False)
    den = cv2.boxFilter(ok, -1, (kw, kh), normalize=False)
    mean = np.where(den >= 0.5 * kw * kh, num / np.maximum(den, 1.0), 0.0)
    # Keep to the leaf (not its casing) at handle height.
    sz = pf.intersect_pixels(frame, uu.ravel(), vv.ravel()).reshape(uu.shape + (2,))
    inside = (sz[..., 0] > sL + 0.03) & (sz[..., 0] < sR - 0.03) & (sz[..., 1] > z0) & (sz[..., 1] < z1)
    mean = np.where(inside, mean, 0.0)
    i, j = np.unravel_index(int(np.argmax(mean)), mean.shape)
    noise = depth_sigma(dist, config.depth_sigma_k) / np.sqrt(kw * kh)
    if mean[i, j] < max(0.035, 4.5 * noise):
        return None
    # The lever's extent: the proud run along the row of the peak.
    row = mean[i] > 0.5 * mean[i, j]
    lo, hi = j, j
    while lo > 0 and row[lo - 1]:
        lo -= 1
    while hi < len(row) - 1 and row[hi + 1]:
        hi += 1
    s_lo, s_hi = sz[i, lo, 0], sz[i, hi, 0]
    length = float(max(abs(s_hi - s_lo) - 0.08 + 0.015, 0.03))  # less the box's own width
    return float((s_lo + s_hi) / 2), float(sz[i, j, 1]), length, float(np.clip(float(mean[i, j]) / 0.06, 0.2, 0.6))


def estimate_handle(
    frame: RGBDFrame,
    door: DoorEstimate,
    *,
    zone: tuple[float, float] = (0.7, 1.35),
    proud: tuple[float, float] = (0.03, 0.12),
    k: float = DEPTH_SIGMA_K,
) -> HandleEstimate | None:
    """The lever handle measured close up (0.5-1.5 m) from depth, given the door.

    The door estimate only says where to look (around its coarse lever, if it has one,
    else the whole leaf at handle height): the leaf's plane is refitted locally (the
    inverse-depth fit of :func:`fit_leaf_plane`, handle points fall out as outliers).
    The lever is the largest lever-shaped connected set of pixels standing ``proud`` m in
    front of that plane at heights ``zone`` m within the leaf, on the 5x5 normalised
    box-filtered distance (noise /5; dropouts left out rather than read as 0). Its axis
    is the principal direction of the points in the leaf's plane; the grasp point is the
    middle of their extent along it (the bar runs from spindle to free end; the
    spindle's neck hides behind it), at the bar axis's depth: the visible half-cylinder's
    mean distance is ``pi/4 r`` in front of the axis, with ``r`` from the bar's apparent
    thickness. The lever points away from the leaf's nearer vertical edge (the latch
    edge). None if no lever-shaped blob is found.
    """
    K = frame.intrinsics
    T = frame.T_world_camera
    cam = T[:3, 3]
    pf = PlaneFrame.from_plane(door.center, door.normal_to_viewer, cam)
    sL, sR = sorted(pf.to_plane(door.edges)[:, 0])
    # Where to look: around the lever seen from afar, if it was, else all of the zone.
    a0, a1, b0, b1 = sL, sR, zone[0], zone[1]
    if door.handle is not None:
        s_h, z_h = pf.to_plane(door.handle.grasp_point)[:2]
        a0, a1 = max(sL, s_h - 0.25), min(sR, s_h + 0.25)
        b0, b1 = max(zone[0], z_h - 0.15), min(zone[1], z_h + 0.15)
    corners = pf.to_world(np.array([a0, a1, a1, a0]), np.array([b1, b1, b0, b0]), 0.05)
    p_cam = (corners - cam) @ T[:3, :3]
    if np.any(p_cam[:, 2] <= 0.1):
        return None
    uv = K.project(p_cam)
    u0, v0 = np.floor(np.clip(uv.min(0) - 10, 0, [K.width - 1, K.height - 1])).astype(int)
    u1, v1 = np.ceil(np.clip(uv.max(0) + 10, 0, [K.width, K.height])).astype(int)
    if u1 - u0 < 10 or v1 - v0 < 10:
        return None
    dist = float(np.median(p_cam[:, 2]))
    stride = 2 if dist < 1.0 else 1  # the bar stays >= 8 samples thick
    region = np.zeros(frame.depth.shape, bool)
    region[v0:v1, u0:u1] = True
    fit = fit_leaf_plane(frame, region, k, stride=2 * stride)
    if fit is None:
        return None
    pf = PlaneFrame.from_plane(fit[0], fit[1], cam)
    sL, sR = sorted(pf.to_plane(door.edges)[:, 0])

    depth = frame.depth[v0:v1:stride, u0:u1:stride]
    vv, uu = np.mgrid[v0:v1:stride, u0:u1:stride]
    ok = depth > 0
    q = np.zeros(depth.shape + (3,))
    q[ok] = pf.to_plane(K.backproject(uu[ok], vv[ok], depth[ok]) @ T[:3, :3].T + cam)
    okf = ok.astype(np.float32)
    num = cv2.boxFilter((q[:, :, 2] * okf).astype(np.float32), -1, (5, 5), normalize=False)
    den = cv2.boxFilter(okf, -1, (5, 5), normalize=False)
    d_smooth = np.where(den >= 5, num / np.maximum(den, 1), 0.0)
    cand = ok & (d_smooth > proud[0]) & (d_smooth < proud[1])
    # Inside the leaf: the casing beside a recessed (push) leaf stands proud of it too.
    cand &= (q[:, :, 1] > zone[0]) & (q[:, :, 1] < zone[1]) & (q[:, :, 0] > sL + 0.015) & (q[:, :, 0] < sR - 0.015)
    n_lbl, lbl, stats, _ = cv2.connectedComponentsWithStats(cand.astype(np.uint8), connectivity=8)
    best = 0
    for j in np.argsort(-stats[1:, cv2.CC_STAT_AREA])[:5] + 1:
        if stats[j, cv2.CC_STAT_AREA] < 15:
            break
        x, y, w, h = stats[j, :4]
        qs = q[y : y + h, x : x + w][lbl[y : y + h, x : x + w] == j]
        ext = np.ptp(qs[:, :2], axis=0)
        # A lever bar: 4-40 cm long, thin, nearer horizontal than vertical (even pressed).
        if 0.04 < ext[0] < 0.4 and ext[1] < max(0.08, ext[0]):
            best = j
            break
    if best == 0:
        return None
    blob = lbl == best
    qs = q[blob]
    core = cv2.erode(blob.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool) & ok
    d_mean = float(np.mean(q[core, 2])) if core.sum() >= 10 else float(np.mean(qs[:, 2]))
    sz = qs[:, :2]
    mu = np.median(sz, axis=0)
    _, vecs = np.linalg.eigh(np.cov((sz - mu).T))
    axis, normal2 = vecs[:, 1], vecs[:, 0]
    t = (sz - mu) @ axis
    perp = (sz - mu) @ normal2
    t_lo, t_hi = np.percentile(t, [1.0, 99.0])
    radius = float(np.clip(np.sqrt(3.0) * np.std(perp), 0.004, 0.03))
    length = float(t_hi - t_lo)
    mid = mu + axis * (t_lo + t_hi) / 2 + normal2 * float(np.median(perp))
    d_axis = d_mean - np.pi / 4 * radius
    grasp = pf.to_world(mid[0], mid[1], d_axis)
    # The lever points away from the latch edge, the leaf's edge nearer to it.
    to_free = -1.0 if (mid[0] - sL) > (sR - mid[0]) else 1.0
    if np.sign(axis[0]) != to_free:
        axis = -axis
    direction = pf.right * axis[0] + pf.up * axis[1]
    direction /= np.linalg.norm(direction)
    area = int(blob.sum())
    conf = float(np.clip(area / 150.0, 0.1, 1.0) * np.clip(1.0 - abs(length - 0.13) / 0.2, 0.2, 1.0))
    return HandleEstimate(grasp_point=grasp, lever_direction=direction, length=max(length, 0.01), standoff=float(d_axis), confidence=conf)


def estimate_door(frame: RGBDFrame, detector: Detector | None = None, config: EstimatorConfig = EstimatorConfig()) -> DoorEstimate | None:
    """Detect and measure the best door in ``frame``; None if there is none.

    ``detector`` defaults to :class:`dora_bt.perception.geometric.GeometricDoorDetector`
    (one shared instance). Detections are tried best first; the first one whose plane
    and edges can be measured wins.
    """
    for det in (detector or _default_detector()).detect(frame):
        if det.label != "door":
            continue
        est = estimate_door_from_detection(frame, det, config)
        if est is not None:
            return est
    return None


_DEFAULT_DETECTOR: list = []


def _default_detector() -> Detector:
    if not _DEFAULT_DETECTOR:
        _DEFAULT_DETECTOR.append(GeometricDoorDetector())
    return _DEFAULT_DETECTOR[0]
