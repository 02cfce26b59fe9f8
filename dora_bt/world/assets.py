"""Where the UR10 model comes from: example-robot-data's URDF and STL meshes.

MuJoCo cannot read the URDF's .dae visuals and does not resolve ``package://``; we
drop the visual elements (the collision STLs serve as visuals too), point every mesh at
example-robot-data's share folder and ask the compiler to keep every link as a body
(``fusestatic="false"``), so that ``ee_link``/``wrist_3_link`` survive as frames.
"""

from __future__ import annotations

import re
from functools import lru_cache
from pathlib import Path

import mujoco

from ..errors import DoraError


class AssetError(DoraError):
    """A robot description that cannot be found or read."""


def example_robot_data_share() -> Path:
    """The folder that holds ``robots/`` of example-robot-data (a cmeel package)."""
    try:
        import cmeel  # noqa: F401  (example-robot-data installs through cmeel)
    except ImportError:
        pass
    import sys

    for entry in sys.path:
        candidate = Path(entry) / "cmeel.prefix" / "share" / "example-robot-data"
        if (candidate / "robots").is_dir():
            return candidate
    raise AssetError("example-robot-data is not installed: pip install example-robot-data")


def ur10_urdf_path() -> Path:
    path = example_robot_data_share() / "robots" / "ur_description" / "urdf" / "ur10_robot.urdf"
    if not path.is_file():
        raise AssetError(f"UR10 URDF not found at {path}")
    return path


@lru_cache(maxsize=1)
def ur10_mjcf_text() -> str:
    """The UR10 URDF rewritten so that MuJoCo compiles it: STL meshes only, absolute paths."""
    urdf = ur10_urdf_path().read_text()
    share = example_robot_data_share()
    urdf = re.sub(r"<visual>.*?</visual>", "", urdf, flags=re.S)
    urdf = urdf.replace("package://example-robot-data/", f"{share}/")
    urdf = re.sub(r"<gazebo>.*?</gazebo>", "", urdf, flags=re.S)
    urdf = re.sub(r"<transmission.*?</transmission>", "", urdf, flags=re.S)
    mujoco_tag = '<mujoco><compiler discardvisual="false" fusestatic="false" strippath="false"/></mujoco>'
    return urdf.replace("</robot>", f"{mujoco_tag}</robot>", 1)


def ur10_spec() -> mujoco.MjSpec:
    """A fresh MjSpec of the UR10 (root body ``base_link``'s children; world-fixed)."""
    try:
        return mujoco.MjSpec.from_string(ur10_mjcf_text())
    except Exception as exc:  # MuJoCo raises ValueError with the parser's message
        raise AssetError(f"cannot compile the UR10 URDF: {exc}") from exc


UR10_JOINTS = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
