"""The tree language: BehaviorTree.CPP v4 XML on the py_trees runtime, robot-free.

``load_tree(path, nodes={...})`` gives a py_trees root that ticks with
``py_trees.trees.BehaviourTree(root)``; ``check_tree`` lists a file's problems. The node
library is BehaviorTree.CPP's (:mod:`.controls`, :mod:`.decorators`, :mod:`.actions`),
with its scripting language (:mod:`.scripting`) and its execution model (:mod:`.runtime`).
"""

from .loader import Problem as Problem
from .loader import TreeProblems as TreeProblems
from .loader import check_tree as check_tree
from .loader import load_tree as load_tree
from .ports import Behaviour as Behaviour
from .ports import PortSpec as PortSpec
from .registry import BUILTINS as BUILTINS
from .registry import NodeModuleError as NodeModuleError
from .registry import Registry as Registry
from .registry import load_node_modules as load_node_modules
from .runtime import SKIPPED as SKIPPED
from .runtime import TreeContext as TreeContext
from .runtime import TreeRoot as TreeRoot
from .runtime import TreeRuntimeError as TreeRuntimeError
