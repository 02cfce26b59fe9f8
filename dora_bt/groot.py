"""BehaviorTree.CPP's Groot2 publisher protocol, for ``dora-bt run --groot``: Groot2's
monitor (or any Groot2 client, e.g. ``btview``) attaches to a running dora-bt mission.

What it serves, as BehaviorTree.CPP 4.8's ``Groot2Publisher`` does
(``loggers/groot2_protocol.h``, ``groot2_publisher.cpp``):

* a ZMQ REP socket on PORT. A request is a 6-byte header (protocol 2, request type,
  request id: ``<BBI``) and, for some types, one more frame; a reply is the 22-byte header
  (the request's header and the tree's 16-byte UUID) and a payload frame:

  - ``T`` FULLTREE: the tree as ``WriteTreeToXML(tree, true, true)`` writes it: one
    ``<BehaviorTree ID _fullpath>`` per tree instance (the main tree's, then each SubTree
    instance's, in creation order), nodes with ``name``, ``_uid`` and their ports (the
    defaults of ports the XML leaves out, too) and pre/post conditions, SubTree
    instances as ``<SubTree ID _fullpath _uid .../>``; then a ``<TreeNodesModel>``;
  - ``S`` STATUS: ``uid`` (uint16 LE) + status (uint8) per node, grouped by tree instance
    as BehaviorTree.CPP's buffer is. The byte is a node's last transition: 1 RUNNING,
    2 SUCCESS, 3 FAILURE, or 10 + the previous status when it went back to IDLE (12: it
    succeeded and was reset); 0 for a node that never ran;
  - ``B`` BLACKBOARD (second frame: ``;``-separated blackboard names): a MessagePack map
    ``{name: {key: value}}``. The names are the tree instances' (the main tree's ID, a
    SubTree instance's path such as ``FirstAttempt`` or ``Sub::5``); each holds the
    entries of that instance's own scope, as BehaviorTree.CPP exports a blackboard's own
    storage (remapped keys live in the parent's); an entry a port declares but no node has
    written is nil, and a blackboard without entries is nil;
  - hooks and breakpoints are not implemented. Requests that only read or clear them are
    answered as BehaviorTree.CPP answers when it has none: ``D`` HOOKS_DUMP ``[]``,
    ``A``/``X`` (remove/disable all) the bare header, ``R``/``U`` (remove, unlock) the
    error ``Node ID not found``. ``I`` HOOK_INSERT gets an error reply saying breakpoints
    are not supported;
  - recording (``r`` TOGGLE_RECORDING) is not implemented: an error reply says so;
    ``t`` GET_TRANSITIONS answers an empty buffer (nothing recorded);
  - malformed requests get BehaviorTree.CPP's error replies (``["error", message]``).

* a ZMQ PUB socket on PORT+1, bound but silent: BehaviorTree.CPP publishes only
  BREAKPOINT_REACHED on it.

The tick loop calls the publisher after every tick (a post-tick handler); it takes the
statuses and the blackboard then, and swaps them in under a lock, so a client sees whole
ticks and the tick loop never waits for the network. A background thread serves requests.

The uids are BehaviorTree.CPP's numbering of the same XML (depth first from 1, a SubTree
before its tree's nodes; ``pub.uids`` maps nodes to them), not dora-bt's loader counter,
and unnamed SubTree instances are named with them (``Sub::10``), as BehaviorTree.CPP names
them. Keys of py_trees' own blackboard clients (``Navigate_<uuid>/goal``) show in the
instance whose namespace holds them.

Differences from BehaviorTree.CPP's replies (``tests/test_groot.py`` compares them):
the status buffer is updated after each tick, BehaviorTree.CPP's at every transition (so
its client may see half a tick); values BehaviorTree.CPP cannot export (nil there) are
given a readable form: numpy arrays as lists (``repr`` when large), dataclasses as maps of
their fields with ``__type``, enums by name, anything else by ``repr``; the tree UUID is
random per publisher (BehaviorTree.CPP sends the same 16 bytes in every process); the
``<TreeNodesModel>`` lists dora-bt's built-ins and the tree's own nodes, BehaviorTree.CPP's
its whole library; XML whitespace, escaping and attribute order differ (the XML is equal
as XML); HOOK_INSERT and TOGGLE_RECORDING get error replies.

Needs pyzmq (``pip install 'dora-bt[groot]'``), imported when a publisher is made.
"""

from __future__ import annotations

import dataclasses
import enum
import struct
import threading
import uuid
import xml.etree.ElementTree as ET
from typing import Any

import py_trees

from .bt.ports import OUTPUT, blackboard_pointer, type_name
from .bt.registry import BUILTINS, model_for
from .bt.runtime import FAILURE, IDLE, POST_CONDITIONS, PRE_CONDITIONS, RUNNING, SKIPPED, SUCCESS
from .errors import DoraError

__all__ = ["DEFAULT_PORT", "Groot2Publisher", "GrootError"]

DEFAULT_PORT = 1667
PROTOCOL_ID = 2
_HEADER = struct.Struct("<BBI")  # protocol, request type, request id
_CODE = {RUNNING: 1, SUCCESS: 2, FAILURE: 3}  # BT::NodeStatus; IDLE is 0
_IDLE_FROM = 10  # groot2_publisher.cpp: a node back to IDLE reports 10 + its previous status
_LITERALS = "/__literals__/"
_MAX_ARRAY = 1000  # numpy arrays up to this size are sent as lists, larger ones by repr


class GrootError(DoraError):
    """The Groot2 publisher cannot start: a port is taken, or pyzmq is missing."""


class Groot2Publisher:
    """Serve a loaded tree (``root``: the TreeRoot ``load_tree`` returned) to Groot2 on
    ``port`` (REP) and ``port + 1`` (PUB), bound on ``host`` (all interfaces by default,
    as BehaviorTree.CPP binds). Call it after every tick; :meth:`close` when done.

    ``port``, ``tree_xml`` (the FULLTREE reply) and ``uids`` (node -> Groot2 uid) are public;
    :meth:`reply` answers one request's frames (what the serving thread sends back)."""

    def __init__(self, root, port: int = DEFAULT_PORT, host: str = "*"):
        try:
            import zmq
        except ImportError:
            raise GrootError("Groot2 monitoring needs pyzmq: pip install 'dora-bt[groot]'") from None
        if not 1 <= port <= 65534:
            raise GrootError(f"Groot2 port {port} is out of range (it and port + 1 must be 1..65535)")
        if isinstance(root, py_trees.trees.BehaviourTree):
            root = root.root
        self.root, self.port = root, port
        self._zmq = zmq
        self._uuid = uuid.uuid4().bytes
        self._build(root)
        self._lock = threading.Lock()
        self._codes = [0] * len(self._records)
        self._seen = [getattr(node, "bt_last", None) for _, node in self._records]
        self._status, self._boards = b"", {}
        self._memo: dict[str, tuple] = {}  # key -> (value, its readable form), of the last snapshot
        self.__call__()
        self._context = zmq.Context()
        self._server = self._context.socket(zmq.REP)
        self._publisher = self._context.socket(zmq.PUB)
        for sock in (self._server, self._publisher):
            sock.setsockopt(zmq.LINGER, 0)
            sock.setsockopt(zmq.SNDTIMEO, 1000)
        try:
            self._server.bind(f"tcp://{host}:{port}")
            self._publisher.bind(f"tcp://{host}:{port + 1}")
        except zmq.ZMQError as exc:
            self._context.destroy(linger=0)
            raise GrootError(f"Groot2 publisher: cannot bind ports {port} and {port + 1} on {host}: {exc} "
                             "(another program, or dora-bt, uses them: choose another with --groot PORT)") from None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, name=f"groot2-publisher-{port}", daemon=True)
        self._thread.start()

    # -- the tree, once ----------------------------------------------------------------
    def _build(self, root) -> None:
        """Number the nodes as BehaviorTree.CPP does, group them by tree instance, write the XML."""
        top = root.decorated
        main_id = getattr(root, "bt_path", None) or root.name
        self.uids: dict[Any, int] = {}  # node -> its uid in Groot2
        self._fullpaths: dict[Any, str] = {}  # SubTree node -> its instance's path
        self._records: list[tuple[int, Any]] = []  # the status buffer's (uid, node), in order
        # tree instances: (blackboard name, tree ID, _fullpath, top node, scope namespace)
        instances = [(main_id, main_id, "", top, _namespace(top))]
        groups: list[list] = [[]]

        def walk(node, group: int, path: str) -> None:
            uid = len(self.uids) + 1
            if uid > 0xFFFF:
                raise GrootError("the tree has more than 65535 nodes, more than Groot2's uids can number")
            self.uids[node] = uid
            groups[group].append((uid, node))
            if _is_subtree(node):
                name = node.bt_attributes.get("name") if hasattr(node, "bt_attributes") else None
                instance = (path + "/" if path else "") + (name or f"{node.subtree_id}::{uid}")
                child = node.children[0]
                instances.append((instance, node.subtree_id, instance, child, _namespace(child)))
                groups.append([])
                self._fullpaths[node] = instance
                walk(child, len(groups) - 1, instance)
            else:
                for child in node.children:
                    walk(child, group, path)

        walk(top, 0, "")
        self._records = [record for group in groups for record in group]
        self._instances = instances
        self._namespaces = {}  # namespace -> blackboard name (the first instance of that scope)
        for name, _tree_id, _fullpath, _node, namespace in instances:
            self._namespaces.setdefault(namespace, name)
        self._by_length = sorted(self._namespaces, key=len, reverse=True)
        self._declared = self._declared_entries()
        self.tree_xml = self._tree_xml()

    def _declared_entries(self) -> list[tuple[str, str]]:
        """(blackboard, key) of every ``{key}`` a node's port names: BehaviorTree.CPP creates
        those entries with the tree, so they are listed (nil) before anything writes them."""
        out = []
        for _uid, node in self._records:
            scope = getattr(node, "bt_scope", None)
            if scope is None or _is_subtree(node):
                continue
            for attribute, text in _ports(node):
                key = blackboard_pointer(text, attribute)
                if key:
                    owner = self._owner(scope.resolve(key))
                    if owner is not None:
                        out.append(owner)
        return out

    def _owner(self, key: str) -> tuple[str, str] | None:
        """(blackboard name, key within it) of an absolute py_trees key."""
        if key.startswith(_LITERALS):
            return None
        for namespace in self._by_length:
            if key.startswith(namespace):
                return self._namespaces[namespace], key[len(namespace):]
        return self._namespaces.get("/", next(iter(self._namespaces.values()))), key

    def _tree_xml(self) -> str:
        root = ET.Element("root", BTCPP_format="4")
        models: dict[str, Any] = {}

        def add(node, parent) -> None:
            if _is_subtree(node):
                element = ET.SubElement(parent, "SubTree", ID=node.subtree_id, _fullpath=self._fullpaths[node])
            else:
                element = ET.SubElement(parent, node.bt_id, name=node.name)
            element.set("_uid", str(self.uids[node]))
            given = dict(_ports(node))
            for attribute, text in given.items():
                element.set(attribute, text)
            if not _is_subtree(node):
                model = models.get(node.bt_id) or models.setdefault(node.bt_id, model_for(node.bt_id, type(node)))
                for port, spec in model.ports.items():  # BehaviorTree.CPP lists the defaults it uses
                    if port in given or spec.default is None:
                        continue
                    text = _text(spec.default)
                    if spec.direction != OUTPUT or blackboard_pointer(text, port) is not None:
                        element.set(port, text)
            for attribute in PRE_CONDITIONS + POST_CONDITIONS:
                if attribute in getattr(node, "bt_attributes", {}):
                    element.set(attribute, node.bt_attributes[attribute])
            if not _is_subtree(node):
                for child in node.children:
                    add(child, element)

        for _name, tree_id, fullpath, top, _scope in self._instances:
            add(top, ET.SubElement(root, "BehaviorTree", ID=tree_id, _fullpath=fullpath))
        for node_id, cls in BUILTINS.items():
            models.setdefault(node_id, model_for(node_id, cls, builtin=True))
        model_root = ET.SubElement(root, "TreeNodesModel")
        for node_id in sorted(set(models) | {"SubTree"}):
            if node_id == "SubTree":
                element = ET.SubElement(model_root, "SubTree", ID="SubTree")
                ET.SubElement(element, "input_port", name="_autoremap", type="bool", default="false").text = (
                    "If true, all the ports with the same name will be remapped")
                continue
            model = models[node_id]
            element = ET.SubElement(model_root, model.kind, ID=node_id)
            for port, spec in model.ports.items():
                attributes = {"name": port, "type": type_name(spec.type)}
                if spec.default is not None:
                    attributes["default"] = _text(spec.default)
                ET.SubElement(element, f"{spec.direction}_port", attributes).text = spec.description or None
        ET.indent(root, space="    ")
        return ET.tostring(root, encoding="unicode")

    # -- after every tick --------------------------------------------------------------
    def __call__(self, tree=None) -> None:
        """Take a snapshot of the statuses and the blackboard (a post-tick handler)."""
        status = bytearray()
        for i, (uid, node) in enumerate(self._records):
            code = _CODE.get(node.status)
            last = getattr(node, "bt_last", None)
            if code is None:  # idle now: report what it last was, as BehaviorTree.CPP does
                if last is not None and last != self._seen[i] and last[0] is not SKIPPED:
                    code = _IDLE_FROM + _CODE.get(last[0], 1)  # (IDLE, tick): halted while RUNNING
                else:
                    previous = self._codes[i]
                    code = previous + _IDLE_FROM if previous in (1, 2, 3) else previous
            self._codes[i], self._seen[i] = code, last
            status += struct.pack("<HB", uid, code)
        boards: dict[str, dict] = {name: {} for name in self._namespaces.values()}
        memo = {}
        for key, value in list(py_trees.blackboard.Blackboard.storage.items()):
            owner = self._owner(key)
            if owner is not None:
                cached = self._memo.get(key)
                if cached is not None and cached[0] is value and _frozen(value):
                    plain = cached[1]  # the same frozen object as last tick: converted already
                else:
                    plain = readable(value)
                memo[key] = (value, plain)
                boards[owner[0]][owner[1]] = plain
        self._memo = memo
        for name, key in self._declared:
            boards[name].setdefault(key, None)
        boards = {name: ({k: board[k] for k in sorted(board)} if board else None) for name, board in boards.items()}
        with self._lock:
            self._status, self._boards = bytes(status), boards

    # -- serving -----------------------------------------------------------------------
    def _serve(self) -> None:
        zmq = self._zmq
        poller = zmq.Poller()
        poller.register(self._server, zmq.POLLIN)
        while not self._stop.is_set():
            try:
                if not poller.poll(100):
                    continue
                frames = self._server.recv_multipart(zmq.NOBLOCK)
            except zmq.ZMQError:  # Again, or the context closing
                if not self._stop.is_set():
                    self._stop.wait(0.01)
                continue
            try:
                reply = self.reply(frames)
            except Exception as exc:  # noqa: BLE001 - a bug here must not stop the server
                reply = [b"error", f"{type(exc).__name__}: {exc}".encode()]
            try:
                self._server.send_multipart(reply)
            except zmq.ZMQError:
                pass  # the client went away; REP is ready for the next request

    def reply(self, frames: list[bytes]) -> list[bytes]:
        """The reply frames to one request (what the serving thread sends)."""
        if not frames or len(frames[0]) != _HEADER.size:
            return _error("wrong request header")
        _protocol, kind, request_id = _HEADER.unpack(frames[0])
        header = _HEADER.pack(PROTOCOL_ID, kind, request_id) + self._uuid
        kind = chr(kind)
        if kind == "T":
            return [header, self.tree_xml.encode()]
        if kind == "S":
            with self._lock:
                return [header, self._status]
        if kind in "BIRUr" and len(frames) != 2:
            return _error("must be 2 parts message")
        if kind == "B":
            with self._lock:
                boards = self._boards
            wanted = {}
            for name in frames[1].decode("utf-8", "replace").split(";"):
                if name in boards:
                    wanted[name] = boards[name]
            return [header, packb({k: wanted[k] for k in sorted(wanted)} or None)]
        if kind == "I":
            return _error("dora-bt's Groot2 publisher does not support breakpoints or hooks")
        if kind in "RU":
            return _error("Node ID not found")  # no hook is ever inserted
        if kind == "D":
            return [header, b"[]"]
        if kind in "AX":
            return [header]
        if kind == "r":
            return _error("dora-bt's Groot2 publisher does not support recording")
        if kind == "t":
            return [header, b""]
        return _error("Request not recognized")

    def close(self) -> None:
        """Stop serving and unbind both ports (idempotent)."""
        thread = getattr(self, "_thread", None)
        if thread is None:
            return
        self._stop.set()
        thread.join(timeout=5)
        self._thread = None
        self._context.destroy(linger=0)

    def __enter__(self) -> Groot2Publisher:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# -- helpers ---------------------------------------------------------------------------


def _error(message: str) -> list[bytes]:
    return [b"error", message.encode()]


def _is_subtree(node) -> bool:
    return getattr(node, "bt_id", None) == "SubTree"


def _namespace(node) -> str:
    scope = getattr(node, "bt_scope", None)
    return scope.namespace if scope is not None else "/"


def _ports(node) -> list[tuple[str, str]]:
    """The XML attributes BehaviorTree.CPP keeps as ports (``IsAllowedPortName``)."""
    reserved = ("name", "ID", "_autoremap") + PRE_CONDITIONS + POST_CONDITIONS
    return [(k, v) for k, v in getattr(node, "bt_attributes", {}).items() if k[:1].isalpha() and k not in reserved]


def _text(value: Any) -> str:
    """A port's default as BehaviorTree.CPP's TreeNodesModel writes it."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return ";".join(_text(v) for v in value)
    if value is IDLE:
        return "IDLE"
    if isinstance(value, enum.Enum):
        return value.name
    return str(value)


def _frozen(value: Any) -> bool:
    """A value taken not to change while it is the same object (a tuple, a frozen dataclass)."""
    if isinstance(value, (tuple, frozenset)):
        return True
    params = getattr(type(value), "__dataclass_params__", None)
    return params is not None and params.frozen


def readable(value: Any, depth: int = 0) -> Any:
    """``value`` as MessagePack (JSON-like) data: what BehaviorTree.CPP's JSON export gives
    for numbers, strings and vectors; a readable form of anything else."""
    try:
        if value is None or isinstance(value, (bool, str)):
            return value
        if value is SKIPPED:
            return "SKIPPED"
        if value is IDLE:
            return "IDLE"
        if isinstance(value, enum.Enum):
            return value.name
        if isinstance(value, int):
            return int(value) if -(2**63) <= value < 2**64 else str(value)
        if isinstance(value, float):
            return float(value)
        if depth > 8:
            return repr(value)
        if type(value).__module__ == "numpy" and hasattr(value, "tolist"):
            if getattr(value, "size", 1) > _MAX_ARRAY:
                return repr(value)
            return readable(value.tolist(), depth + 1)
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            fields = {f.name: readable(getattr(value, f.name), depth + 1) for f in dataclasses.fields(value)}
            fields["__type"] = type_name(type(value))  # as the TreeNodesModel names a port's type
            return {k: fields[k] for k in sorted(fields)}
        if isinstance(value, dict):
            items = {str(k): readable(v, depth + 1) for k, v in value.items()}
            return {k: items[k] for k in sorted(items)}
        if isinstance(value, (list, tuple, set, frozenset)):
            return [readable(v, depth + 1) for v in value]
        return repr(value)
    except Exception as exc:  # noqa: BLE001 - a value whose repr or fields fail: say so, do not stop the tick
        return f"<{type(value).__name__}: unreadable ({type(exc).__name__})>"


def packb(value: Any) -> bytes:
    """MessagePack of :func:`readable` data, byte for byte as ``nlohmann::json::to_msgpack``
    packs the same JSON: the smallest integer and container formats, and a float as float32
    where that is exact."""
    out = bytearray()
    _pack(value, out)
    return bytes(out)


_FLOAT32_MAX = 3.4028234663852886e38


def _pack(value: Any, out: bytearray) -> None:
    if value is None or isinstance(value, bool):
        out.append({None: 0xC0, False: 0xC2, True: 0xC3}[value])
    elif isinstance(value, int):
        if 0 <= value < 0x80 or -32 <= value < 0:
            out += struct.pack(">b" if value < 0 else ">B", value)
        elif value >= 0:
            for code, fmt, limit in ((0xCC, "B", 0xFF), (0xCD, "H", 0xFFFF), (0xCE, "I", 0xFFFFFFFF), (0xCF, "Q", 2**64 - 1)):
                if value <= limit:
                    out += struct.pack(">B" + fmt, code, value)
                    break
        else:
            for code, fmt, limit in ((0xD0, "b", -(2**7)), (0xD1, "h", -(2**15)), (0xD2, "i", -(2**31)), (0xD3, "q", -(2**63))):
                if value >= limit:
                    out += struct.pack(">B" + fmt, code, value)
                    break
    elif isinstance(value, float):
        single = -_FLOAT32_MAX <= value <= _FLOAT32_MAX and struct.unpack(">f", struct.pack(">f", value))[0] == value
        out += struct.pack(">Bf", 0xCA, value) if single else struct.pack(">Bd", 0xCB, value)
    elif isinstance(value, str):
        data = value.encode("utf-8", "replace")
        _head(len(data), out, 0xA0, 31, (0xD9, "B", 0xFF), (0xDA, "H", 0xFFFF), (0xDB, "I", None))
        out += data
    elif isinstance(value, list):
        _head(len(value), out, 0x90, 15, (0xDC, "H", 0xFFFF), (0xDD, "I", None))
        for item in value:
            _pack(item, out)
    elif isinstance(value, dict):
        _head(len(value), out, 0x80, 15, (0xDE, "H", 0xFFFF), (0xDF, "I", None))
        for key, item in value.items():
            _pack(str(key), out)
            _pack(item, out)
    else:
        _pack(repr(value), out)


def _head(n: int, out: bytearray, fix: int, fix_max: int, *formats) -> None:
    if n <= fix_max:
        out.append(fix | n)
        return
    for code, fmt, limit in formats:
        if limit is None or n <= limit:
            out += struct.pack(">B" + fmt, code, n)
            return
