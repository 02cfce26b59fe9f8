"""Ports: what a node declares, and how an XML attribute's text becomes a value.

A port is an input, an output or both (BehaviorTree.CPP's ``BidirectionalPort``). In XML
an attribute either names a blackboard entry, ``{key}`` (``{=}`` is the port's own name),
or is a literal that is converted by the port's declared type the way BehaviorTree.CPP's
``convertFromString`` does: numbers, bools (``true/false/1/0`` and ``True/TRUE``...),
strings as written, ``;``-separated vectors, NodeStatus names.

dora-bt's behaviours (and users' nodes) declare ports with py_trees'
:class:`~py_trees.ports.PortInformation`; the built-in nodes declare :class:`PortSpec`
directly. :func:`ports_of` gives both the same shape, for the loader, the checker and
Groot2's TreeNodesModel.
"""

from __future__ import annotations

import enum
import math
import re
import typing
from dataclasses import dataclass
from typing import Any

import py_trees
import py_trees.ports

from ..errors import DoraError

INPUT, OUTPUT, INOUT = "input", "output", "inout"


class PortValueError(DoraError):
    """A literal that does not convert to its port's type."""


@dataclass(frozen=True)
class PortSpec:
    """One port of a node: ``direction`` is ``input``, ``output`` or ``inout``; ``type`` a
    Python type (``float``, ``int``, ``bool``, ``str``, ``list[float]``, a class); ``default``
    the value used when the XML does not set the port (``None``: no default)."""

    name: str
    direction: str = INPUT
    type: Any = str
    default: Any = None
    description: str = ""
    required: bool = True

    @property
    def has_default(self) -> bool:
        return self.default is not None


def ports_of(cls: type) -> dict[str, PortSpec]:
    """Every port a node class declares: a built-in's ``PORTS``, or py_trees' ``INPUT_PORTS``
    and ``OUTPUT_PORTS`` (``PortInformation``)."""
    ports = getattr(cls, "PORTS", None)
    if ports is not None:
        return dict(ports)
    out: dict[str, PortSpec] = {}
    for direction, attr in ((INPUT, "INPUT_PORTS"), (OUTPUT, "OUTPUT_PORTS")):
        for name, info in (getattr(cls, attr, None) or {}).items():
            out[name] = PortSpec(
                name,
                direction,
                info.data_type,
                info.default_value,
                info.description,
                bool(info.required),
            )
    return out


# -- attribute text ----------------------------------------------------------------

_POINTER = re.compile(r"^\{([^{}]*)\}$")


def blackboard_pointer(text: str, port: str = "") -> str | None:
    """The key an attribute names (``{key}``; ``{=}`` is the port's own name), or None for a literal."""
    match = _POINTER.match(text.strip()) if len(text.strip()) >= 3 else None
    if match is None:
        return None
    key = match.group(1).strip()
    return port if key == "=" else key


# -- types -------------------------------------------------------------------------


class unsigned(int):
    """BehaviorTree.CPP's ``unsigned``: an integer >= 0 (milliseconds of Sleep, Timeout, Delay)."""


_SCALARS = {bool: "bool", int: "int", unsigned: "unsigned int", float: "double", str: "std::string"}


def type_name(tp: Any) -> str:
    """The type as Groot2's TreeNodesModel writes it (C++ names for the scalar types)."""
    if tp in _SCALARS:
        return _SCALARS[tp]
    if tp is py_trees.common.Status:
        return "BT::NodeStatus"
    args = typing.get_args(tp)
    origin = typing.get_origin(tp)
    if origin in (list, tuple) and args:
        return f"std::vector<{type_name(args[0])}>"
    if origin is typing.Union or (origin is not None and type(None) in args):
        inner = [a for a in args if a is not type(None)]
        return type_name(inner[0]) if len(inner) == 1 else " | ".join(type_name(a) for a in inner)
    if isinstance(tp, type):
        return f"{tp.__module__}.{tp.__qualname__}" if tp.__module__ != "builtins" else tp.__qualname__
    return str(tp)


def convertible(tp: Any) -> bool:
    """Whether a literal can give a value of this type (else only a ``{key}`` can)."""
    if tp in _SCALARS or tp is Any or tp is py_trees.common.Status:
        return True
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        return True
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (list, tuple):
        return bool(args) and convertible(args[0])
    if origin is typing.Union or (origin is not None and type(None) in args):
        return any(convertible(a) for a in args if a is not type(None))
    return False


_INT = re.compile(r"^[+-]?\d+$")


def convert_from_string(text: str, tp: Any, what: str = "value") -> Any:
    """``text`` as a value of type ``tp``, as BehaviorTree.CPP's ``convertFromString``.

    Stricter than BehaviorTree.CPP 4.8 in one way, on purpose: the whole text must be a
    number (``std::from_chars`` and ``std::stod`` stop at the first bad character and keep
    what came before, so ``"3m"`` is 3 there; here it is an error). Raises PortValueError."""

    def fail(expected: str):
        raise PortValueError(f"{what} {text!r} is not {expected}")

    if tp is str or tp is Any:
        return text
    if tp is bool:
        if text in ("1", "true", "True", "TRUE"):
            return True
        if text in ("0", "false", "False", "FALSE"):
            return False
        fail("a bool (true/false/1/0)")
    if tp is int or tp is unsigned:
        if _INT.match(text) and (tp is int or int(text) >= 0):
            return int(text)
        fail("an integer" if tp is int else "an integer >= 0")
    if tp is float:
        try:
            value = float(text)
        except ValueError:
            fail("a number")
        if not math.isfinite(value) and text.strip().lower() not in ("inf", "-inf", "+inf", "infinity", "-infinity"):
            fail("a finite number")
        return value
    if tp is py_trees.common.Status:
        names = {"SUCCESS": tp.SUCCESS, "FAILURE": tp.FAILURE, "RUNNING": tp.RUNNING, "IDLE": tp.INVALID}
        if text in names:
            return names[text]
        if text == "SKIPPED":
            from .runtime import SKIPPED

            return SKIPPED
        fail("a NodeStatus (SUCCESS, FAILURE, RUNNING, SKIPPED, IDLE)")
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        for member in tp:
            if member.name == text or str(member.value) == text:
                return member
        fail(f"one of {', '.join(m.name for m in tp)}")
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (list, tuple) and args:
        parts = [] if text == "" else text.split(";")
        values = [convert_from_string(p, args[0], what) for p in parts]
        return values if origin is list else tuple(values)
    if origin is typing.Union or (origin is not None and type(None) in args):
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return convert_from_string(text, arg, what)
            except PortValueError as exc:
                errors.append(str(exc))
        fail(f"any of {type_name(tp)}")
    fail(f"convertible to {type_name(tp)} (only a {{key}} can set this port)")


class Behaviour(py_trees.ports.BehaviourWithPorts):
    """py_trees' behaviour with ports, reading its inputs as BehaviorTree.CPP's ``getInput``
    does: a string entry (a SubTree's literal, a script's string) is converted by the port's
    type, an integer is accepted by a float port (scripts store ``2`` as an integer).

    Abstract (it declares no ports): subclass it and declare ``INPUT_PORTS``/``OUTPUT_PORTS``.
    """

    def get_input(self, port_name: str, default: Any = None) -> Any:
        try:
            return super().get_input(port_name, default)
        except TypeError:
            value = self.blackboard_client.get(port_name)
            data_type = self.input_ports()[port_name].data_type
            if data_type is float and isinstance(value, int) and not isinstance(value, bool):
                return float(value)
            if isinstance(value, str):
                try:
                    return convert_from_string(value, data_type, f"{self.name}: port {port_name!r}:")
                except PortValueError:
                    pass
            raise

