"""Manipulation skills on the :class:`dora_bt.interface.Robot`: non-blocking steps
(``start`` / ``poll`` / ``abort``) that the behaviour layer wraps in py_trees leaves.
No mujoco, mink or ground truth here."""

from .door_opening import AdaptiveOpen as AdaptiveOpen
from .door_opening import ApproachPreGrasp as ApproachPreGrasp
from .door_opening import DoorTarget as DoorTarget
from .door_opening import Grasp as Grasp
from .door_opening import MoveHand as MoveHand
from .door_opening import MoveIn as MoveIn
from .door_opening import OpenTrace as OpenTrace
from .door_opening import Release as Release
from .door_opening import SequenceResult as SequenceResult
from .door_opening import Skill as Skill
from .door_opening import SkillResult as SkillResult
from .door_opening import Unlatch as Unlatch
from .door_opening import door_opening_skills as door_opening_skills
from .door_opening import open_door_sequence as open_door_sequence
from .door_opening import run_sequence as run_sequence
from .door_opening import run_skill as run_skill
from .door_opening import resolve_grasp_yaw as resolve_grasp_yaw
from .door_opening import standoff_base_pose as standoff_base_pose
