"""py_trees behaviours with ports, the nodes a dora-bt tree may name."""

from .base import RobotBehaviour as RobotBehaviour
from .base import parameter as parameter
from .doorway import PassThrough as PassThrough
from .kitchen import DetectFront as DetectFront
from .kitchen import GraspFront as GraspFront
from .kitchen import NavigateToFront as NavigateToFront
from .kitchen import OpenFront as OpenFront
from .kitchen import ReleaseFront as ReleaseFront
from .manipulation import AdaptiveOpen as AdaptiveOpen
from .manipulation import FaultIs as FaultIs
from .manipulation import Grasp as Grasp
from .manipulation import OpensBy as OpensBy
from .manipulation import DoorAjar as DoorAjar
from .manipulation import PushLeaf as PushLeaf
from .manipulation import Release as Release
from .manipulation import Unlatch as Unlatch
from .navigation import BackUp as BackUp
from .navigation import Navigate as Navigate
from .navigation import NavigateToHandle as NavigateToHandle
from .navigation import TurnInPlace as TurnInPlace
from .perception import DetectDoor as DetectDoor
from .perception import DetectHandle as DetectHandle
from .perception import DoorwayClear as DoorwayClear
from .perception import LookAtHandle as LookAtHandle
from .perception import RemeasureIfAtEdge as RemeasureIfAtEdge
