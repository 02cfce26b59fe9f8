"""Door opening as non-blocking skills on the :class:`dora_bt.interface.Robot`: a
compatibility module that re-exports the names it held before the skills were split,
one module per capability:

* :mod:`dora_bt.skills.skill`: the framework (:class:`Skill`, :class:`SkillResult`,
  :class:`MoveHand`, the status strings);
* :mod:`dora_bt.skills.target`: the door as the skills see it (:class:`DoorTarget`,
  :func:`resolve_grasp_yaw`, :func:`standoff_base_pose`) and the grasp frame;
* :mod:`dora_bt.skills.grasping`: :class:`ApproachPreGrasp`, :class:`MoveIn`,
  :class:`Grasp`, :class:`Release`;
* :mod:`dora_bt.skills.unlatching`: :class:`Unlatch` and the lever's kinematics;
* :mod:`dora_bt.skills.opening`: :class:`AdaptiveOpen`, :class:`OpenTrace`;
* :mod:`dora_bt.skills.sequencing`: the steps in order (:func:`door_opening_skills`)
  and the blocking runners (:func:`run_skill`, :func:`run_sequence`,
  :func:`open_door_sequence`).

New code imports from :mod:`dora_bt.skills` or from those modules.
"""

from .grasping import ApproachPreGrasp as ApproachPreGrasp
from .grasping import Grasp as Grasp
from .grasping import MoveIn as MoveIn
from .grasping import Release as Release
from .grasping import _let_go_text as _let_go_text
from .opening import AdaptiveOpen as AdaptiveOpen
from .opening import OpenTrace as OpenTrace
from .opening import _OpenLaw as _OpenLaw
from .sequencing import SequenceResult as SequenceResult
from .sequencing import door_opening_skills as door_opening_skills
from .sequencing import open_door_sequence as open_door_sequence
from .sequencing import run_sequence as run_sequence
from .sequencing import run_skill as run_skill
from .skill import FAILURE as FAILURE
from .skill import GRIPPER_OPEN as GRIPPER_OPEN
from .skill import RUNNING as RUNNING
from .skill import SUCCESS as SUCCESS
from .skill import MoveHand as MoveHand
from .skill import Skill as Skill
from .skill import SkillResult as SkillResult
from .skill import _pose_error as _pose_error
from .target import DEFAULT_GRASP_YAW as DEFAULT_GRASP_YAW
from .target import Z_WORLD as Z_WORLD
from .target import DoorTarget as DoorTarget
from .target import _rotation as _rotation
from .target import _unit as _unit
from .target import resolve_grasp_yaw as resolve_grasp_yaw
from .target import standoff_base_pose as standoff_base_pose
from .unlatching import Unlatch as Unlatch
from .unlatching import _UnlatchLaw as _UnlatchLaw
