"""BehaviorTree.CPP v4 XML -> a py_trees tree, checked on the way.

The loader reads ``<root BTCPP_format="4">`` files with their ``<include path="...">``s,
picks the main tree (``main_tree_to_execute``, or the only ``<BehaviorTree>``), and builds
it node by node: built-in nodes (:mod:`.controls`, :mod:`.decorators`, :mod:`.actions`),
``<SubTree>`` instances with their own blackboard scope, and the behaviours it is given by
ID. Every problem it meets is kept with its file and line; :func:`check_tree` returns them
all, :func:`load_tree` raises :class:`TreeProblems` on the first error.

What it checks: malformed XML; unknown node IDs; attributes that are not ports of their
node; literals that do not convert to their port's type; missing required ports; the
number of children; missing and recursive SubTrees; missing includes; script syntax
errors (with the column); and, as a warning, a ``{key}`` that is read but that no node
writes.
"""

from __future__ import annotations

import difflib
import itertools
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

import py_trees
import py_trees.ports

from ..errors import DoraError
from .decorators import SubTree
from .ports import INOUT, INPUT, OUTPUT, PortSpec, PortValueError, blackboard_pointer, convert_from_string, convertible, type_name
from .registry import GENERIC_TAGS, NodeModel, Registry
from .runtime import POST_CONDITIONS, PRE_CONDITIONS, BtNode, Conditions, PortBinding, Scope, TreeContext, TreeRoot
from .xmlsource import Element, XmlSyntaxError, parse_xml

CONDITION_ATTRIBUTES = PRE_CONDITIONS + POST_CONDITIONS
SCRIPT_PORTS = {"Script": "code", "ScriptCondition": "code", "Precondition": "if"}


@dataclass(frozen=True)
class Problem:
    """One thing wrong (``error``) or suspicious (``warning``) with a tree file."""

    file: str
    line: int
    message: str
    severity: str = "error"
    column: int | None = None

    @property
    def where(self) -> str:
        if not self.line:
            return self.file
        return f"{self.file}:{self.line}" + (f":{self.column}" if self.column else "")

    def __str__(self) -> str:
        return f"{self.where}: {self.severity}: {self.message}"


class TreeProblems(DoraError):
    """A tree that cannot be loaded; ``problems`` holds every problem found."""

    def __init__(self, problems: list[Problem]):
        self.problems = problems
        errors = [p for p in problems if p.severity == "error"]
        more = f" (and {len(errors) - 1} more: dora-bt check lists them)" if len(errors) > 1 else ""
        super().__init__(f"{errors[0].where}: {errors[0].message}{more}")


def _suggest(name: str, known) -> str:
    close = difflib.get_close_matches(name, list(known), n=1, cutoff=0.75)
    return f" (did you mean {close[0]}?)" if close else ""


def _namespace_part(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_\-:]", "_", text) or "_"


class Loader:
    def __init__(self, registry: Registry, context: TreeContext):
        self.registry = registry
        self.context = context
        self.problems: list[Problem] = []
        self.trees: dict[str, Element] = {}
        self.subtree_models: dict[str, dict[str, str | None]] = {}
        self.documents: list[Element] = []
        self.literals: dict[str, Any] = {}
        self.constants: dict[str, str] = {}
        self.reads: list[tuple[str, str, Element, str]] = []
        self.writes: set[str] = set()
        self._uid = itertools.count(1)

    # -- problems -----------------------------------------------------------------
    def problem(self, element: Element | None, message: str, attribute: str | None = None,
                severity: str = "error", file: str = "", line: int = 0, column: int | None = None) -> None:
        if element is not None:
            file, line = element.where(attribute)
        found = Problem(file, line, message, severity, column)
        if found not in self.problems:  # a subtree instantiated twice has its problems once
            self.problems.append(found)

    def warning(self, element: Element, message: str, attribute: str | None = None) -> None:
        self.problem(element, message, attribute, severity="warning")

    @property
    def failed(self) -> bool:
        return any(p.severity == "error" for p in self.problems)

    # -- documents ------------------------------------------------------------------
    def read(self, data: bytes, display: str, path: Path | None, including: tuple = ()) -> None:
        try:
            root = parse_xml(data, display)
        except XmlSyntaxError as exc:
            self.problem(None, f"malformed XML ({exc.message})", file=exc.file, line=exc.line, column=exc.column)
            return
        if root.tag != "root":
            self.problem(root, f'the top element must be <root BTCPP_format="4">, not <{root.tag}>')
            return
        fmt = root.get("BTCPP_format")
        if fmt is None:
            self.warning(root, '<root> has no BTCPP_format="4": dora-bt reads BehaviorTree.CPP v4 trees')
        elif fmt != "4":
            self.problem(root, f'BTCPP_format="{fmt}": dora-bt reads BehaviorTree.CPP v4 trees '
                               "(BehaviorTree.CPP's convert_v3_to_v4.py converts older ones)", attribute="BTCPP_format")
            return
        self.documents.append(root)
        models = [c for c in root.children if c.tag == "TreeNodesModel"]
        if len(models) > 1:
            self.problem(models[1], "only one <TreeNodesModel> is allowed per file")
        for child in root.children:
            if child.tag == "include":
                self._include(child, path, including)
            elif child.tag == "BehaviorTree":
                self._tree(child, len([c for c in root.children if c.tag == "BehaviorTree"]))
            elif child.tag == "TreeNodesModel":
                self._model(child)
            else:
                self.problem(child, f"<{child.tag}> cannot stand under <root> (expected <BehaviorTree>, <include> or <TreeNodesModel>)")

    def _include(self, element: Element, path: Path | None, including: tuple) -> None:
        target_text = element.get("path")
        if element.get("ros_pkg"):
            self.problem(element, "<include ros_pkg=...> needs ROS; give a path relative to this file", attribute="ros_pkg")
            return
        if not target_text:
            self.problem(element, '<include> needs a path="..." attribute')
            return
        base = path.parent if path is not None else Path.cwd()
        target = Path(target_text) if os.path.isabs(target_text) else base / target_text
        display = os.path.normpath(target) if not os.path.isabs(target_text) else target_text
        if not target.is_file():
            self.problem(element, f"include {target_text!r}: no such file ({display})", attribute="path")
            return
        resolved = target.resolve()
        if resolved in including:
            self.problem(element, f"include {target_text!r} includes itself", attribute="path")
            return
        self.read(target.read_bytes(), str(display), target, including + (resolved,))

    def _tree(self, element: Element, count: int) -> None:
        tree_id = element.get("ID")
        if not tree_id:
            if count > 1:
                self.problem(element, "a <BehaviorTree> needs an ID when the file holds several")
                return
            tree_id = "MainTree"
        if tree_id in self.registry:
            self.problem(element, f"BehaviorTree ID {tree_id!r} is the name of a node", attribute="ID")
            return
        if tree_id in self.trees:
            first = self.trees[tree_id]
            self.problem(element, f"BehaviorTree {tree_id!r} is defined twice (first at {first.file}:{first.line})", attribute="ID")
            return
        if len(element.children) != 1:
            self.problem(element, f"BehaviorTree {tree_id!r} must have exactly 1 child, not {len(element.children)}")
        self.trees[tree_id] = element

    def _model(self, element: Element) -> None:
        """SubTree port models (defaults and mandatory ports), as BehaviorTree.CPP reads them."""
        for node in element.children:
            if node.tag != "SubTree" or not node.get("ID"):
                continue
            ports = self.subtree_models.setdefault(node.get("ID"), {})
            for port in node.children:
                if port.tag in ("input_port", "output_port", "inout_port") and port.get("name"):
                    ports[port.get("name")] = port.get("default")

    def main_tree(self) -> str | None:
        if not self.documents:
            return None
        first = self.documents[0]
        main = first.get("main_tree_to_execute")
        if main:
            if main not in self.trees:
                self.problem(first, f"main_tree_to_execute={main!r}: no BehaviorTree with that ID"
                             + _suggest(main, self.trees), attribute="main_tree_to_execute")
                return None
            return main
        if len(self.trees) == 1:
            return next(iter(self.trees))
        if not self.trees:
            self.problem(first, "the file holds no <BehaviorTree>")
        else:
            self.problem(first, f"the file holds {len(self.trees)} trees ({', '.join(self.trees)}) and no "
                                "main_tree_to_execute: name the one to run")
        return None

    # -- building -------------------------------------------------------------------
    def build_tree(self, tree_id: str, scope: Scope, prefix: str, stack: tuple[str, ...]):
        element = self.trees[tree_id]
        if not element.children:
            return None
        return self.build(element.children[0], scope, prefix, stack + (tree_id,))

    def build(self, element: Element, scope: Scope, prefix: str, stack: tuple[str, ...]):
        tag = element.tag
        if tag == "SubTree":
            return self.build_subtree(element, scope, prefix, stack)
        if tag in ("BehaviorTree", "root", "include", "TreeNodesModel"):
            self.problem(element, f"<{tag}> cannot stand inside a tree")
            return None
        if tag in GENERIC_TAGS:
            node_id = element.get("ID")
            if not node_id:
                self.problem(element, f"<{tag}> needs an ID naming the node")
                return None
        else:
            node_id = tag
            if element.get("ID") is not None:
                self.problem(element, f"<{tag}> takes no ID attribute (only <SubTree> and <Action ID=...> do)", attribute="ID")
        model = self.registry.get(node_id)
        if model is None:
            hint = _suggest(node_id, self.registry.ids())
            if node_id in self.trees:
                hint = f' (a BehaviorTree of that ID exists: write <SubTree ID="{node_id}"/>)'
            self.problem(element, f"unknown node <{node_id}>{hint}; `dora-bt nodes` lists the known ones")
            for child in element.children:
                self.build(child, scope, prefix, stack)
            return None
        n = len(element.children)
        if n < model.min_children or (model.max_children is not None and n > model.max_children):
            self.problem(element, f"<{node_id}> {self._children_rule(model)}, not {n}")
        children = [self.build(child, scope, prefix, stack) for child in element.children]
        name = element.get("name") or node_id
        uid = next(self._uid)
        path = prefix + name
        bindings = self.port_bindings(element, model, scope)
        conditions = self.conditions(element, scope)
        scripts_ok = self.script_ports(element, model, bindings, scope)
        if any(child is None for child in children) or bindings is None or conditions is False or not scripts_ok:
            return None
        node = self.instantiate(element, model, name, children, scope, bindings, uid)
        if node is None:
            return None
        self._stamp(node, element, node_id, path, uid, scope, conditions)
        return node

    def _children_rule(self, model: NodeModel) -> str:
        low, high = model.min_children, model.max_children
        if high == 0:
            return "takes no children"
        if low == high:
            return f"takes exactly {low} child" + ("ren" if low != 1 else "")
        if high is None:
            return f"takes {low} or more children"
        return f"takes {low} to {high} children"

    def _stamp(self, node, element: Element, node_id: str, path: str, uid: int, scope: Scope, conditions) -> None:
        node.bt_id = node_id
        node.bt_path = path
        node.bt_uid = uid
        node.bt_source = f"{element.file}:{element.line}"
        node.bt_tag = element.tag  # as written: "Sequence", "SubTree", "Action" (with an ID), ...
        node.bt_attributes = dict(element.attrib)  # as written in the XML
        node.bt_context = self.context
        node.bt_scope = scope
        if conditions:
            node.bt_conditions = conditions

    def port_bindings(self, element: Element, model: NodeModel, scope: Scope) -> dict | None:
        """``port -> ("key", absolute key, text) | ("literal", value, text)``, or None on an error."""
        ok = True
        given: dict[str, str] = {}
        for attribute, text in element.attrib.items():
            if attribute == "name" or (attribute == "ID" and element.tag in GENERIC_TAGS) or attribute in CONDITION_ATTRIBUTES:
                continue
            if attribute == "_autoremap":
                self.warning(element, "_autoremap only means something on a <SubTree>", attribute)
                continue
            if not attribute[:1].isalpha():
                continue  # BehaviorTree.CPP keeps other attributes (Groot2's _description, ...) aside
            if attribute not in model.ports:
                ports = ", ".join(model.ports) or "none"
                self.problem(element, f"<{model.id}> has no port {attribute!r} (its ports: {ports})"
                             + _suggest(attribute, model.ports), attribute)
                ok = False
                continue
            given[attribute] = text
        for port, spec in model.ports.items():
            if port not in given and spec.direction != OUTPUT and spec.required and spec.default is None:
                self.problem(element, f"<{model.id}> needs its port {port!r} ({type_name(spec.type)})")
                ok = False
        bindings: dict[str, tuple] = {}
        for port, text in given.items():
            spec = model.ports[port]
            key = blackboard_pointer(text, port)
            if key is not None:
                if not key:
                    self.problem(element, f"port {port!r}: an empty blackboard key {{}}", port)
                    ok = False
                    continue
                absolute, constant = scope.lookup(key)
                if constant is not None and spec.direction == INPUT:
                    value = self.convert(element, model, port, constant, spec)
                    if value is _BAD:
                        ok = False
                    else:
                        bindings[port] = ("literal", value, constant)
                    continue
                bindings[port] = ("key", absolute, key)
                if spec.direction in (INPUT, INOUT):
                    self.reads.append((absolute, key, element, port))
                if spec.direction in (OUTPUT, INOUT):
                    self.writes.add(absolute)
            elif spec.direction == OUTPUT:
                self.problem(element, f"output port {port!r} of <{model.id}> needs a {{key}} to write to, not {text!r}", port)
                ok = False
            else:
                value = self.convert(element, model, port, text, spec)
                if value is _BAD:
                    ok = False
                else:
                    bindings[port] = ("literal", value, text)
        return bindings if ok else None

    def convert(self, element: Element, model: NodeModel, port: str, text: str, spec: PortSpec):
        if not convertible(spec.type):
            self.problem(element, f"port {port!r} of <{model.id}> takes a {type_name(spec.type)}, which a literal "
                                  f"cannot give: name a blackboard entry, {{key}}", port)
            return _BAD
        try:
            return convert_from_string(text, spec.type, f"port {port!r} of <{model.id}>:")
        except PortValueError as exc:
            self.problem(element, str(exc), port)
            return _BAD

    def parse_script(self, element: Element, attribute: str, text: str, scope: Scope):
        from .scripting import ScriptSyntaxError, parse_script

        try:
            script = parse_script(text)
        except ScriptSyntaxError as exc:
            line, column = element.value_position(attribute, exc.offset)
            self.problem(None, f"{attribute}: script syntax error: {exc.message}", file=element.file, line=line, column=column)
            return None
        for name in script.reads:
            self.reads.append((scope.resolve(name), name, element, attribute))
        for name in script.writes:
            self.writes.add(scope.resolve(name))
        return script

    def conditions(self, element: Element, scope: Scope):
        """The node's pre/post-condition scripts: a Conditions, None if it has none, False on an error."""
        scripts = {}
        ok = True
        for attribute in CONDITION_ATTRIBUTES:
            text = element.get(attribute)
            if text is None:
                continue
            script = self.parse_script(element, attribute, text, scope)
            if script is None:
                ok = False
            else:
                scripts[attribute] = script
        if not ok:
            return False
        return Conditions(scope, scripts) if scripts else None

    def script_ports(self, element: Element, model: NodeModel, bindings: dict | None, scope: Scope) -> bool:
        """Scripts in ``code``/``if`` are parsed now (errors with their column); SetBlackboard's
        literal ``output_key`` is a write. False on a syntax error."""
        if bindings is None or not model.builtin:
            return True
        if model.id == "SetBlackboard" and "output_key" in bindings and bindings["output_key"][0] == "literal":
            self.writes.add(scope.resolve(bindings["output_key"][1]))
        port = SCRIPT_PORTS.get(model.id)
        if port is not None and port in bindings and bindings[port][0] == "literal":
            return self.parse_script(element, port, bindings[port][1], scope) is not None
        return True

    def instantiate(self, element: Element, model: NodeModel, name: str, children: list, scope: Scope,
                    bindings: dict, uid: int):
        cls = model.cls
        try:
            if issubclass(cls, BtNode):
                if model.kind == "Control":
                    node = cls(name, children)
                elif model.kind == "Decorator":
                    node = cls(name, children[0])
                else:
                    node = cls(name)
                ports = {}
                for port, (kind, value, text) in bindings.items():
                    ports[port] = PortBinding(key=value, text=text) if kind == "key" else PortBinding(value=value, text=text)
                node.bt_init(self.context, scope, ports)
                return node
            if model.kind == "Decorator":
                node = cls(name=name, child=children[0])
            elif model.kind == "Control":
                node = cls(name=name, children=children)
            else:
                node = cls(name=name)
        except Exception as exc:  # a user's class that cannot be built from the XML
            self.problem(element, f"<{model.id}> ({model.origin}) cannot be created: {type(exc).__name__}: {exc}")
            return None
        if isinstance(node, py_trees.ports.PortsMixin):
            remaps = {}
            for port, (kind, value, _text) in bindings.items():
                if kind == "key":
                    remaps[port] = value
                else:
                    key = f"/__literals__/{uid}/{port}"
                    self.literals[key] = value
                    remaps[port] = key
            try:
                node.setup_ports(port_remappings=remaps, subtree_namespace=scope.namespace)
            except Exception as exc:
                self.problem(element, f"<{model.id}>: its ports cannot be set up: {type(exc).__name__}: {exc}")
                return None
        return node

    def build_subtree(self, element: Element, scope: Scope, prefix: str, stack: tuple[str, ...]):
        subtree_id = element.get("ID")
        if not subtree_id:
            self.problem(element, "<SubTree> needs an ID naming the BehaviorTree it runs")
            return None
        if element.children:
            self.problem(element, f"<SubTree ID={subtree_id!r}> takes no children (its tree is the BehaviorTree of that ID)")
        if subtree_id not in self.trees:
            self.problem(element, f"SubTree {subtree_id!r}: no BehaviorTree with that ID" + _suggest(subtree_id, self.trees), "ID")
            return None
        if subtree_id in stack:
            chain = " -> ".join(stack[stack.index(subtree_id):] + (subtree_id,))
            self.problem(element, f"SubTree {subtree_id!r} includes itself ({chain})", "ID")
            return None
        name = element.get("name")
        uid = next(self._uid)
        instance = name or f"{subtree_id}::{uid}"
        autoremap = False
        if element.get("_autoremap") is not None:
            try:
                autoremap = convert_from_string(element.get("_autoremap"), bool, "_autoremap")
            except PortValueError as exc:
                self.problem(element, str(exc), "_autoremap")
        remap: dict[str, str] = {}  # the instance's key -> the parent's key
        constants: dict[str, str] = {}  # the instance's key -> literal text

        def bind(port: str, text: str) -> None:
            key = blackboard_pointer(text, port)
            if key is not None:
                remap[port] = key
            else:
                constants[port] = text

        for attribute, text in element.attrib.items():
            if attribute in ("ID", "name", "_autoremap") or attribute in CONDITION_ATTRIBUTES or not attribute[:1].isalpha():
                continue
            bind(attribute, text)
        for port, default in self.subtree_models.get(subtree_id, {}).items():
            if port in remap or port in constants or autoremap:
                continue
            if default is None:
                self.problem(element, f"SubTree {subtree_id!r}: its <TreeNodesModel> port {port!r} has no default and is not remapped")
            else:
                bind(port, default)
        namespace = scope.namespace + _namespace_part(instance) + "/"
        child_scope = Scope(namespace, scope, remap, constants, autoremap)
        for key, text in constants.items():
            self.constants[namespace + key] = text
            self.writes.add(namespace + key)
        conditions = self.conditions(element, scope)
        child = self.build_tree(subtree_id, child_scope, prefix + instance + "/", stack)
        if child is None or conditions is False:
            return None
        node = SubTree(name or subtree_id, child, subtree_id)
        node.bt_init(self.context, scope)
        path = prefix + (name or subtree_id)
        self._stamp(node, element, "SubTree", path, uid, scope, conditions)
        return node

    def unwritten_keys(self) -> None:
        seen = set()
        for absolute, key, element, attribute in self.reads:
            if absolute in self.writes or absolute in self.literals or (absolute, element.line) in seen:
                continue
            seen.add((absolute, element.line))
            self.warning(element, f"{{{key}}} is read here but no node writes it", attribute)


_BAD = object()


def _unique_paths(top) -> None:
    """A node's path is its SubTree instances' names and its own (``FirstAttempt/Grasp``);
    where two nodes share one, each gets BehaviorTree.CPP's ``::uid`` suffix."""
    nodes = list(top.iterate())
    counts: dict[str, int] = {}
    for node in nodes:
        counts[node.bt_path] = counts.get(node.bt_path, 0) + 1
    for node in nodes:
        if counts[node.bt_path] > 1:
            node.bt_path = f"{node.bt_path}::{node.bt_uid}"


def _source(tree: str | Path) -> tuple[bytes, str, Path | None]:
    if isinstance(tree, str) and tree.lstrip().startswith("<"):
        return tree.encode("utf-8"), "<string>", None
    path = Path(tree)
    if not path.is_file():
        raise TreeProblems([Problem(str(tree), 0, "no such file")])
    return path.read_bytes(), str(tree), path


def build(tree: str | Path, nodes: Mapping[str, type] | None = None, *, registry: Registry | None = None,
          clock: Callable[[], float] | None = None) -> tuple[TreeRoot | None, list[Problem]]:
    """Build the tree and gather every problem; the root is None when there are errors."""
    registry = registry if registry is not None else Registry(nodes)
    context = TreeContext(clock)
    loader = Loader(registry, context)
    data, display, path = _source(tree)
    loader.read(data, display, path, (path.resolve(),) if path is not None else ())
    main = loader.main_tree() if not loader.failed else None
    root = None
    if main is not None:
        top = loader.build_tree(main, Scope("/"), "", ())
        # The main tree's ports in <TreeNodesModel> are its interface: what the application
        # sets on the root blackboard before the first tick (BehaviorTree.CPP's rootBlackboard).
        loader.writes.update("/" + port for port in loader.subtree_models.get(main, {}))
        loader.unwritten_keys()
        if top is not None and not loader.failed:
            _unique_paths(top)
            element = loader.trees[main]
            root = TreeRoot(main, top, context, loader.literals, loader.constants, source=f"{element.file}:{element.line}")
    problems = sorted(loader.problems, key=lambda p: (p.severity != "error", p.file, p.line))
    return (root if not any(p.severity == "error" for p in problems) else None), problems


def load_tree(tree: str | Path, nodes: Mapping[str, type] | None = None, *, registry: Registry | None = None,
              clock: Callable[[], float] | None = None) -> TreeRoot:
    """Load a BehaviorTree.CPP v4 tree (a file path, or XML text) into a py_trees root.

    ``nodes`` maps XML IDs to behaviour classes (besides the built-ins). Tick the result with
    ``py_trees.trees.BehaviourTree(root)``; a tree of pure logic needs no ``setup()``.
    Raises :class:`TreeProblems` (file:line: message) on the first error; warnings are in
    ``root.warnings``."""
    root, problems = build(tree, nodes, registry=registry, clock=clock)
    if root is None:
        raise TreeProblems(problems)
    root.warnings = [p for p in problems if p.severity == "warning"]
    return root


def check_tree(tree: str | Path, nodes: Mapping[str, type] | None = None, *, registry: Registry | None = None) -> list[Problem]:
    """Every problem of a tree file, errors first; an empty list means it is clean."""
    try:
        return build(tree, nodes, registry=registry)[1]
    except TreeProblems as exc:
        return exc.problems
