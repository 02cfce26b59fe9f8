"""Manipulation skills on the :class:`dora_bt.interface.Robot`: non-blocking steps
(``start`` / ``poll`` / ``abort``) that the behaviour layer wraps in py_trees leaves.
No mujoco, mink or ground truth here.

One module per capability: :mod:`.skill` (the framework), :mod:`.target` (the door as
the skills see it), :mod:`.grasping`, :mod:`.unlatching`, :mod:`.opening`, :mod:`.pushing` (a leaf too far open to grasp) and
:mod:`.sequencing` (the steps in order, blocking runners). :mod:`.door_opening`
re-exports them under the module's old name."""

from .grasping import ApproachPreGrasp as ApproachPreGrasp
from .grasping import ArmHome as ArmHome
from .grasping import Grasp as Grasp
from .grasping import MoveIn as MoveIn
from .grasping import Release as Release
from .opening import AdaptiveOpen as AdaptiveOpen
from .opening import OpenTrace as OpenTrace
from .pushing import PushLeaf as PushLeaf
from .sequencing import SequenceResult as SequenceResult
from .sequencing import door_opening_skills as door_opening_skills
from .sequencing import open_door_sequence as open_door_sequence
from .sequencing import run_sequence as run_sequence
from .sequencing import run_skill as run_skill
from .skill import FAILURE as FAILURE
from .skill import RUNNING as RUNNING
from .skill import SUCCESS as SUCCESS
from .skill import MoveHand as MoveHand
from .skill import Skill as Skill
from .skill import SkillResult as SkillResult
from .target import DoorTarget as DoorTarget
from .target import resolve_grasp_yaw as resolve_grasp_yaw
from .target import standoff_base_pose as standoff_base_pose
from .unlatching import Unlatch as Unlatch
