"""Which XML IDs a tree may name: BehaviorTree.CPP's built-in nodes, and behaviours given
by ID (dora-bt's own, users' ``--nodes`` modules).

A node class is a py_trees behaviour. Its kind (what Groot2 calls it) comes from its
base: a ``py_trees.decorators.Decorator`` is a Decorator, a ``py_trees.composites.Composite``
a Control, anything else an Action unless the class says ``NODE_TYPE = "Condition"``.
Its ports come from ``INPUT_PORTS``/``OUTPUT_PORTS`` (py_trees' ``PortInformation``).
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import sys
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import py_trees
import py_trees.ports

from ..errors import DoraError
from .actions import ACTIONS
from .controls import CONTROLS
from .decorators import DECORATORS
from .ports import PortSpec, ports_of
from .runtime import BtNode

BUILTINS: dict[str, type] = {**CONTROLS, **DECORATORS, **ACTIONS}
GENERIC_TAGS = ("Action", "Condition", "Control", "Decorator")  # <Action ID="MyNode"/>
STRUCTURE_TAGS = ("root", "BehaviorTree", "SubTree", "include", "TreeNodesModel")


class NodeModuleError(DoraError):
    """A ``--nodes`` module that cannot be loaded, or that clashes with known nodes."""


@dataclass(frozen=True)
class NodeModel:
    """What the loader and Groot2 need to know of a node type."""

    id: str
    cls: type
    kind: str  # Action | Condition | Control | Decorator
    ports: dict[str, PortSpec]
    builtin: bool
    min_children: int
    max_children: int | None
    origin: str = ""


def node_kind(cls: type) -> str:
    kind = getattr(cls, "NODE_TYPE", None)
    if issubclass(cls, py_trees.decorators.Decorator):
        return "Decorator" if kind in (None, "Action", "SubTree") else kind
    if issubclass(cls, py_trees.composites.Composite):
        return "Control"
    return kind if kind in ("Action", "Condition") else "Action"


def model_for(node_id: str, cls: type, builtin: bool = False, origin: str = "") -> NodeModel:
    kind = node_kind(cls)
    if kind == "Decorator":
        low, high = 1, 1
    elif kind == "Control":
        low, high = getattr(cls, "MIN_CHILDREN", 1), getattr(cls, "MAX_CHILDREN", None)
    else:
        low, high = 0, 0
    return NodeModel(node_id, cls, kind, ports_of(cls), builtin, low, high, origin or cls.__module__)


class Registry:
    """Built-ins plus ``nodes`` (XML ID -> behaviour class). A node may not take a
    built-in's ID: BehaviorTree.CPP refuses that too."""

    def __init__(self, nodes: Mapping[str, type] | None = None, origins: Mapping[str, str] | None = None):
        self.models: dict[str, NodeModel] = {name: model_for(name, cls, builtin=True) for name, cls in BUILTINS.items()}
        for name, cls in (nodes or {}).items():
            self.add(name, cls, (origins or {}).get(name, ""))

    def add(self, name: str, cls: type, origin: str = "") -> None:
        if not (isinstance(cls, type) and issubclass(cls, py_trees.behaviour.Behaviour)):
            raise NodeModuleError(f"node {name!r} is {cls!r}, not a py_trees behaviour class")
        if name in BUILTINS or name in STRUCTURE_TAGS or name in GENERIC_TAGS:
            raise NodeModuleError(f"node {name!r} ({origin or cls.__module__}) takes the name of a BehaviorTree.CPP built-in")
        known = self.models.get(name)
        if known is not None and known.cls is not cls:
            raise NodeModuleError(f"node {name!r} is defined twice: in {known.origin} and in {origin or cls.__module__}")
        self.models[name] = model_for(name, cls, origin=origin)

    def get(self, name: str) -> NodeModel | None:
        return self.models.get(name)

    def __contains__(self, name: str) -> bool:
        return name in self.models

    def ids(self) -> list[str]:
        return sorted(self.models)


def _is_node_class(obj, module_name: str) -> bool:
    """A concrete py_trees behaviour class defined in the module (not imported into it)."""
    if not (inspect.isclass(obj) and issubclass(obj, py_trees.behaviour.Behaviour)):
        return False
    if obj.__module__ != module_name or obj.__name__.startswith("_") or inspect.isabstract(obj):
        return False
    if issubclass(obj, py_trees.ports.PortsMixin):  # a ports base class that declares no ports is abstract
        return hasattr(obj, "INPUT_PORTS") and hasattr(obj, "OUTPUT_PORTS")
    return not issubclass(obj, BtNode)


def load_node_module(spec: str, fresh: bool = False) -> dict[str, type]:
    """The nodes a user module defines: ``FILE.py``, a package's folder, or ``package.module``.

    A module may list them in ``NODES`` (a dict of XML ID -> class, or a list of classes);
    otherwise every py_trees behaviour class defined in it (not imported into it, not
    starting with ``_``) is a node under its class name. ``fresh`` imports it again (its
    files changed). Raises NodeModuleError with one line that says what went wrong, and where."""
    path = Path(spec)
    if fresh:
        _forget(spec, path)
    try:
        if spec.endswith(".py") or path.is_file():
            if not path.is_file():
                raise NodeModuleError(f"--nodes {spec}: no such file")
            module = _import_path(f"dora_bt_user_nodes.{path.stem}_{abs(hash(str(path.resolve()))) % 10**8}", path)
        elif path.is_dir() and (path / "__init__.py").is_file():
            module = _import_path(path.resolve().name, path / "__init__.py", package_dir=path)
        else:
            module = _import_module(spec)
    except NodeModuleError:
        raise
    except SyntaxError as exc:
        raise NodeModuleError(f"cannot load nodes from {spec}: SyntaxError: {exc.msg} (line {exc.lineno})") from None
    except ModuleNotFoundError as exc:
        if exc.name and spec.startswith(exc.name):
            raise NodeModuleError(f"cannot load nodes from {spec}: no such module (give FILE.py or an importable package.module)") from None
        raise NodeModuleError(f"cannot load nodes from {spec}: {_one_line(exc)}") from None
    except Exception as exc:  # a user module's own bug: report it in one line, with its line
        raise NodeModuleError(f"cannot load nodes from {spec}: {_one_line(exc)}") from None
    nodes: dict[str, type] = {}
    declared = getattr(module, "NODES", None)
    if isinstance(declared, Mapping):
        nodes = dict(declared)
    elif isinstance(declared, (list, tuple)):
        nodes = {cls.__name__: cls for cls in declared}
    else:
        nodes = {name: obj for name, obj in vars(module).items() if _is_node_class(obj, module.__name__)}
    if not nodes:
        raise NodeModuleError(f"--nodes {spec} defines no py_trees behaviour classes")
    for name, cls in nodes.items():
        if not (inspect.isclass(cls) and issubclass(cls, py_trees.behaviour.Behaviour)):
            raise NodeModuleError(f"--nodes {spec}: NODES[{name!r}] is not a py_trees behaviour class")
    return nodes


def _forget(spec: str, path: Path) -> None:
    """Drop a user module (and its submodules) from ``sys.modules``, so that it is imported anew."""
    if spec.endswith(".py") or path.is_file():
        prefix = f"dora_bt_user_nodes.{path.stem}_"
    elif path.is_dir():
        prefix = path.resolve().name
    else:
        prefix = spec.split(".")[0]
    for name in [n for n in sys.modules if n == prefix or n.startswith(prefix + ".") or
                 (prefix.startswith("dora_bt_user_nodes.") and n.startswith(prefix))]:
        del sys.modules[name]


def node_module_files(specs: list[str] | None) -> list[Path]:
    """The source files of the ``--nodes`` modules (to watch for changes)."""
    files: list[Path] = []
    for spec in specs or []:
        path = Path(spec)
        if spec.endswith(".py") or path.is_file():
            files.append(path)
        elif path.is_dir():
            files += sorted(path.rglob("*.py"))
        else:
            module = sys.modules.get(spec)
            source = getattr(module, "__file__", None)
            if source:
                source = Path(source)
                files += sorted(source.parent.rglob("*.py")) if source.name == "__init__.py" else [source]
    return files


def _import_path(name: str, path: Path, package_dir: Path | None = None):
    """A module (or, with ``package_dir``, a package) from its file, under ``name``."""
    if name in sys.modules:
        return sys.modules[name]
    locations = [str(package_dir)] if package_dir is not None else None
    module_spec = importlib.util.spec_from_file_location(name, path, submodule_search_locations=locations)
    module = importlib.util.module_from_spec(module_spec)
    sys.modules[name] = module
    try:
        module_spec.loader.exec_module(module)
    except BaseException:
        sys.modules.pop(name, None)
        raise
    return module


def _import_module(name: str):
    """``package.module``, importable, or found from the current folder (as ``python -m``
    would: the ``dora-bt`` script does not put the current folder on the path)."""
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name != name.split(".")[0] or str(Path.cwd()) in sys.path:
            raise
    sys.path.insert(0, str(Path.cwd()))
    return importlib.import_module(name)


def _one_line(exc: BaseException) -> str:
    frames = traceback.extract_tb(exc.__traceback__)
    where = f" ({Path(frames[-1].filename).name}, line {frames[-1].lineno})" if frames else ""
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}{where}"


def load_node_modules(specs: list[str] | None, fresh: bool = False) -> tuple[dict[str, type], dict[str, str]]:
    """All nodes of the ``--nodes`` modules, and where each came from; a name defined in
    two modules is an error."""
    nodes: dict[str, type] = {}
    origins: dict[str, str] = {}
    for spec in specs or []:
        for name, cls in load_node_module(spec, fresh).items():
            if name in nodes and nodes[name] is not cls:
                raise NodeModuleError(f"node {name!r} is defined both in {origins[name]} and in {spec}")
            nodes[name] = cls
            origins[name] = spec
    return nodes, origins
