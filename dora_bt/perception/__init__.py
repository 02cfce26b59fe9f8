"""Perception: door and handle detection, 3-D estimation, fusion, view checks.

numpy and cv2 only. Perception sees what a real robot's camera gives: RGB, depth,
intrinsics and ``T_world_camera`` (see :class:`dora_bt.interface.RGBDFrame`).
"""

from .detection import Detection2D as Detection2D
from .detection import Detector as Detector
from .estimation import DoorEstimate as DoorEstimate
from .estimation import EstimatorConfig as EstimatorConfig
from .estimation import HandleEstimate as HandleEstimate
from .estimation import estimate_door as estimate_door
from .estimation import estimate_door_from_detection as estimate_door_from_detection
from .estimation import estimate_handle as estimate_handle
from .fusion import FusedDoor as FusedDoor
from .fusion import FusedHandle as FusedHandle
from .fusion import fuse_door_estimates as fuse_door_estimates
from .fusion import fuse_handle_estimates as fuse_handle_estimates
from .geometric import GeometricDoorDetector as GeometricDoorDetector
from .view import ViewCheck as ViewCheck
from .view import check_view as check_view
from .view import propose_base_pose as propose_base_pose
from .yolo import YoloDetector as YoloDetector
from .yolo import YoloModelError as YoloModelError
