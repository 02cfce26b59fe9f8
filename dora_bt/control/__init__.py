"""Contact control for door opening: numpy only (no mujoco, mink or cv2 here)."""

from .adaptive import AdaptiveConfig as AdaptiveConfig
from .adaptive import AdaptiveDoorController as AdaptiveDoorController
from .adaptive import ControlError as ControlError
from .adaptive import ControlOutput as ControlOutput
from .adaptive import scaled_to_radius as scaled_to_radius
from .filters import ButterworthLowPass as ButterworthLowPass
from .filters import ForceTare as ForceTare
from .filters import GraspMonitor as GraspMonitor
from .filters import GraspState as GraspState
from .filters import GraspStatus as GraspStatus
from .filters import ForceSample as ForceSample
from .filters import WrenchConditioner as WrenchConditioner
from .filters import force_governor as force_governor
