"""Pictures of a scene for people: an overview camera next to the robot's wrist camera."""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import mujoco
import numpy as np

from ..errors import DoraError
from .door import DoorSpec
from .scenes import build_scene
from .sim import World


def overview_image(world: World, width: int = 640, height: int = 480) -> np.ndarray:
    """RGB (H, W, 3) from behind and above the robot, looking at the mission's door."""
    truth = world.truth.door()
    x, y, _ = world.truth.base_pose()
    door = truth.center
    cam = mujoco.MjvCamera()
    cam.lookat[:] = (0.5 * (door[0] + x), 0.5 * (door[1] + y), 0.8)
    ahead = door[:2] - np.array([x, y])  # MuJoCo's free camera looks along its azimuth
    cam.azimuth = float(np.rad2deg(np.arctan2(ahead[1], ahead[0]))) + 35.0
    cam.elevation = -30.0
    cam.distance = float(np.linalg.norm(ahead)) + 2.5
    with mujoco.Renderer(world.model, height, width) as r:
        r.update_scene(world.data, cam)
        return r.render().copy()


def scene_picture(name: str, door: DoorSpec | None, seed: int | None, out: str, view: bool = False) -> Path:
    """Render scene ``name`` to the PNG ``out`` (overview | wrist camera); optionally open the viewer."""
    path = Path(out)
    if path.suffix.lower() != ".png":
        raise DoraError(f"--out must name a .png file, got {out!r}")
    if not path.parent.exists():
        raise DoraError(f"folder {path.parent} does not exist")
    scene = build_scene(name, door=door, seed=seed)
    world = World(scene, seed=seed or 0)
    world.step(0.2)
    frame = world.robot.rgbd()
    picture = np.hstack([overview_image(world), frame.rgb])
    if not cv2.imwrite(str(path), cv2.cvtColor(picture, cv2.COLOR_RGB2BGR)):
        raise DoraError(f"cannot write {path}")
    if view:
        if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
            raise DoraError("--view needs a display (DISPLAY is not set); the PNG was written")
        import mujoco.viewer

        mujoco.viewer.launch(world.model, world.data)
    world.close()
    return path
