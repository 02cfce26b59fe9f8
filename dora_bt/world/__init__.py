"""The simulated DORA world: the only package that imports mujoco and mink."""

import os

# Headless rendering unless the user chose a GL backend; must precede the first mujoco import.
os.environ.setdefault("MUJOCO_GL", "egl")

from .door import DoorLook as DoorLook
from .door import DoorSpec as DoorSpec
from .scenes import SCENES as SCENES
from .scenes import Scene as Scene
from .scenes import build_scene as build_scene
from .scenes import cached_scene as cached_scene
from .sim import DoorTruth as DoorTruth
from .sim import GroundTruth as GroundTruth
from .sim import SensorNoise as SensorNoise
from .sim import SimRobot as SimRobot
from .sim import World as World
