"""Multi-frame fusion of door and handle estimates with median/MAD outlier rejection.

Each estimate's deviation from the median (centre: 3-D distance; normal: angle; width:
difference) is compared with a robust scale, ``1.4826 x MAD`` of the deviations (the
standard deviation for Gaussian data), floored at a minimum that reflects what a good
single frame achieves. An estimate beyond ``k`` scales in any of them is rejected; the
rest are averaged. Categorical answers (opens towards the viewer, hinge side) are
confidence-weighted votes of the kept estimates. The spread returned is the standard
deviation of the kept estimates (what the behaviour tree may threshold on).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidSpec
from .estimation import DoorEstimate, HandleEstimate

MAD_TO_SIGMA = 1.4826


@dataclass(frozen=True, eq=False)
class FusedDoor:
    """The fused estimate and its spread over the kept frames.

    ``center_std`` (3,) m, ``normal_std_deg``, ``width_std`` m: standard deviations of
    the kept estimates. ``kept``: indices of the estimates used; ``rejected``: the rest.
    """

    estimate: DoorEstimate
    center_std: np.ndarray
    normal_std_deg: float
    width_std: float
    kept: tuple[int, ...]
    rejected: tuple[int, ...]

    def __post_init__(self):
        if not self.kept:
            raise InvalidSpec("FusedDoor", "kept", self.kept, "at least one estimate")


@dataclass(frozen=True, eq=False)
class FusedHandle:
    """The fused handle; ``grasp_std`` (3,) m over the kept estimates."""

    estimate: HandleEstimate
    grasp_std: np.ndarray
    kept: tuple[int, ...]
    rejected: tuple[int, ...]


def _keep(dev: np.ndarray, k: float, floor: float) -> np.ndarray:
    """Inliers of deviations ``dev`` (>= 0) by median/MAD: within the median plus
    ``k`` robust scales, the scale floored at ``floor``."""
    med = np.median(dev)
    scale = max(MAD_TO_SIGMA * np.median(np.abs(dev - med)), floor)
    return dev <= med + k * scale


def _angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.degrees(np.arccos(np.clip(a @ b, -1.0, 1.0)))


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def fuse_door_estimates(
    estimates: Sequence[DoorEstimate],
    *,
    k: float = 3.0,
    center_floor: float = 0.01,
    normal_floor_deg: float = 1.0,
    width_floor: float = 0.01,
) -> FusedDoor | None:
    """Fuse estimates of one door from several frames (see the module docstring).

    The floors (m, deg) are the smallest robust scales used, so that a few frames that
    happen to agree to a millimetre do not reject a good one. None for no estimates.
    """
    ests = [e for e in estimates if e is not None]
    if not ests:
        return None
    idx = np.array([i for i, e in enumerate(estimates) if e is not None])
    C = np.array([e.center for e in ests])
    # Normals towards the viewer are comparable even where the side votes differ.
    N = np.array([e.normal_to_viewer for e in ests])
    W = np.array([e.width for e in ests])
    c_med = np.median(C, axis=0)
    n_med = _unit(np.median(N, axis=0))
    w_med = np.median(W)
    keep = (
        _keep(np.linalg.norm(C - c_med, axis=1), k, center_floor)
        & _keep(_angle_deg(N, n_med), k, normal_floor_deg)
        & _keep(np.abs(W - w_med), k, width_floor)
    )
    if not keep.any():
        keep[:] = True
    kept = [e for e, ok in zip(ests, keep) if ok]
    Ck, Nk, Wk = C[keep], N[keep], W[keep]
    center = Ck.mean(0)
    measured = [e for e in kept if e.height_measured]
    height = float(np.mean([e.height for e in measured])) if measured else float(np.mean([e.height for e in kept]))
    if measured:
        center[2] = float(np.mean([e.center[2] for e in measured]))
    n_view = _unit(Nk.mean(0))

    # Opens towards the viewer: a confidence-weighted vote.
    votes = [(e.opens_towards_viewer, e.opens_confidence) for e in kept if e.opens_towards_viewer is not None]
    opens, opens_conf = None, 0.0
    if votes:
        w_true = sum(c + 1e-6 for v, c in votes if v)
        w_false = sum(c + 1e-6 for v, c in votes if not v)
        opens = w_true >= w_false
        opens_conf = float(abs(w_true - w_false) / (w_true + w_false) * np.mean([c for _, c in votes]))
    normal = n_view if opens is not False else -n_view

    edges = np.array([e.edges for e in kept]).mean(0)
    edges[:, 2] = center[2]
    # Hinge: the side vote decides; the hinge point is the mean of the agreeing frames.
    hinge_votes = [e for e in kept if e.hinge_index is not None]
    hinge_index = hinge_side = hinge_point = None
    hinge_conf = 0.0
    handle = None
    if hinge_votes:
        w = np.zeros(2)
        for e in hinge_votes:
            w[e.hinge_index] += e.hinge_confidence + 1e-6
        hinge_index = int(np.argmax(w))
        agree = [e for e in hinge_votes if e.hinge_index == hinge_index]
        hinge_point = np.mean([e.hinge_point for e in agree], axis=0)
        hinge_side = "left" if np.dot(hinge_point - center, np.cross(normal, [0.0, 0.0, 1.0])) > 0 else "right"
        hinge_conf = float((w[hinge_index] - w[1 - hinge_index]) / w.sum() * np.mean([e.hinge_confidence for e in agree]))
        handles = [e.handle for e in agree if e.handle is not None]
        if handles:
            fh = fuse_handle_estimates(handles)
            handle = fh.estimate if fh is not None else None

    spread_c = Ck.std(0) if len(Ck) > 1 else np.zeros(3)
    spread_n = float(np.sqrt(np.mean(_angle_deg(Nk, n_view) ** 2))) if len(Nk) > 1 else 0.0
    mean_conf = lambda name: float(np.mean([getattr(e, name) for e in kept]))
    fused = DoorEstimate(
        center=center,
        normal=normal,
        width=float(Wk.mean()),
        height=height,
        edges=edges,
        opens_towards_viewer=opens,
        hinge_index=hinge_index,
        hinge_side=hinge_side,
        hinge_point=hinge_point,
        handle=handle,
        height_measured=bool(measured),
        touches_border=all(e.touches_border for e in kept),
        recess=float(np.median([e.recess for e in kept])),
        center_confidence=mean_conf("center_confidence"),
        normal_confidence=mean_conf("normal_confidence"),
        width_confidence=mean_conf("width_confidence"),
        height_confidence=float(max(e.height_confidence for e in kept)),
        opens_confidence=float(np.clip(opens_conf, 0.0, 1.0)),
        hinge_confidence=float(np.clip(hinge_conf, 0.0, 1.0)),
        detection_score=mean_conf("detection_score"),
        camera_position=kept[-1].camera_position,
        hinge_axis=_unit(np.mean([e.hinge_axis for e in kept], axis=0)),
    )
    kept_idx = tuple(int(i) for i in idx[keep])
    rejected = tuple(int(i) for i in range(len(estimates)) if i not in kept_idx)
    return FusedDoor(fused, spread_c, spread_n, float(Wk.std()) if len(Wk) > 1 else 0.0, kept_idx, rejected)


def fuse_handle_estimates(estimates: Sequence[HandleEstimate], *, k: float = 3.0, floor: float = 0.005) -> FusedHandle | None:
    """Fuse handle estimates: median/MAD rejection on the grasp point, then the mean."""
    hs = [h for h in estimates if h is not None]
    if not hs:
        return None
    idx = np.array([i for i, h in enumerate(estimates) if h is not None])
    P = np.array([h.grasp_point for h in hs])
    keep = _keep(np.linalg.norm(P - np.median(P, axis=0), axis=1), k, floor)
    kept = [h for h, ok in zip(hs, keep) if ok]
    d = np.array([h.lever_direction for h in kept]).sum(0)
    fused = HandleEstimate(
        grasp_point=P[keep].mean(0),
        lever_direction=_unit(d) if np.linalg.norm(d) > 1e-9 else kept[0].lever_direction,
        length=float(np.mean([h.length for h in kept])),
        standoff=float(np.mean([h.standoff for h in kept])),
        confidence=float(np.mean([h.confidence for h in kept])),
    )
    kept_idx = tuple(int(i) for i in idx[keep])
    rejected = tuple(int(i) for i in range(len(estimates)) if i not in kept_idx)
    return FusedHandle(fused, P[keep].std(0) if keep.sum() > 1 else np.zeros(3), kept_idx, rejected)
