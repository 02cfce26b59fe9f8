"""``dora_bt.groot``: BehaviorTree.CPP's Groot2 publisher protocol, checked with a real
Groot2 client (btview's ``Groot2Client``) and against BehaviorTree.CPP 4.8's own
``Groot2Publisher`` (``behaviortreepy``) serving the same tree.

The same XML gives the same FULLTREE (as XML: tags, attributes, uids, ``_fullpath``s),
the same status buffer after every tick, and byte-equal BLACKBOARD replies. Differences
that the comparison finds and keeps (each is asserted below, so a change shows):

* the tree UUID in the reply header is random per publisher; BehaviorTree.CPP's is the
  same 16 bytes in every process (``CreateRandomUUID`` uses a default-seeded mt19937);
* FULLTREE: the ``<TreeNodesModel>`` lists dora-bt's built-ins and the tree's nodes, not
  BehaviorTree.CPP's library (dora-bt has no LoopInt/LoopDouble/LoopBool/LoopString,
  SkipUnlessUpdated, WaitValueUpdate, WasEntryUpdated; it has SequenceStar; it types
  SetBlackboard's and ScriptCondition's ports std::string, not BT::AnyTypeAllowed);
  attribute order (BehaviorTree.CPP's follows a hash map), whitespace and escaping
  (``&apos;``) differ;
* BLACKBOARD: values BehaviorTree.CPP cannot export (nil there) have a readable form here
  (lists, maps with ``__type``, names, ``repr``);
* HOOK_INSERT and TOGGLE_RECORDING get an error reply (no breakpoints, no recording);
  BehaviorTree.CPP inserts the hook / starts recording. They are not sent to it here.
"""

from __future__ import annotations

import dataclasses
import socket
import struct
import subprocess
import sys
import threading
import xml.etree.ElementTree as ET

import numpy as np
import py_trees
import pytest

zmq = pytest.importorskip("zmq", reason="pyzmq is not installed (pip install 'dora-bt[groot]')")
msgpack = pytest.importorskip("msgpack", reason="msgpack (to read the BLACKBOARD replies) is not installed (pip install 'dora-bt[groot]')")
btview_client = pytest.importorskip("btview.client", reason="btview (a Groot2 client) is not installed (pip install 'dora-bt[test]')")

from btview.model import NodeStatus

from dora_bt.bt import load_tree
from dora_bt.groot import Groot2Publisher, GrootError, readable

Status = py_trees.common.Status
LETTERS = {"R": Status.RUNNING, "S": Status.SUCCESS, "F": Status.FAILURE}
CODES = {Status.RUNNING: 1, Status.SUCCESS: 2, Status.FAILURE: 3}


def free_port_pair() -> int:
    """A port p with p and p + 1 free (Groot2 uses both)."""
    for _ in range(50):
        with socket.socket() as a:
            a.bind(("", 0))
            port = a.getsockname()[1]
            if port >= 65535:
                continue
            with socket.socket() as b:
                try:
                    b.bind(("", port + 1))
                except OSError:
                    continue
        return port
    raise RuntimeError("no two consecutive free ports")


class Script:
    """Scripted leaves: the leaf named N returns the letters of SCRIPTS[N] in turn (cycling)."""

    def __init__(self, scripts: dict[str, str]):
        self.scripts, self.calls = scripts, {}

    def next(self, name: str) -> str:
        script = self.scripts.get(name, "S")
        i = self.calls.get(name, 0)
        self.calls[name] = i + 1
        return script[i % len(script)]


def dora_leaf(script: Script):
    class Act(py_trees.behaviour.Behaviour):
        def update(self):
            return LETTERS[script.next(self.name)]

    return Act


def dora_tree(xml: str, script: Script):
    """The tree loaded by dora-bt, ticked on a manual clock: (root, BehaviourTree)."""
    py_trees.blackboard.Blackboard.storage.clear()
    root = load_tree(xml, nodes={"Act": dora_leaf(script)})
    tree = py_trees.trees.BehaviourTree(root)
    tree.setup(clock=lambda: 0.0)
    return root, tree


class Requester:
    """Raw Groot2 requests (a REQ socket), for what btview's client does not ask."""

    def __init__(self, port: int):
        self.context = zmq.Context()
        self.port = port
        self.socket = self._socket()

    def _socket(self):
        sock = self.context.socket(zmq.REQ)
        sock.setsockopt(zmq.RCVTIMEO, 3000)
        sock.setsockopt(zmq.LINGER, 0)
        sock.connect(f"tcp://127.0.0.1:{self.port}")
        return sock

    def __call__(self, kind: str, *payload: bytes, request_id: int = 0x01020304, header: bytes | None = None):
        head = header if header is not None else struct.pack("<BBI", 2, ord(kind), request_id)
        self.socket.send_multipart([head, *payload])
        return self.socket.recv_multipart()

    def close(self):
        self.context.destroy(linger=0)


def statuses(buffer: bytes) -> list[tuple[int, int]]:
    return [struct.unpack_from("<HB", buffer, i) for i in range(0, len(buffer), 3)]


# -- a pure-logic tree, watched with btview's Groot2 client ----------------------------

LOGIC = """
<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence name="Steps">
      <Act name="First"/>
      <SubTree ID="Work" name="Job" item="{item}"/>
      <Act name="Last"/>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Work">
    <Sequence name="WorkSteps">
      <Script code="item := 'bolt'; count := 3"/>
      <Act name="Inside"/>
    </Sequence>
  </BehaviorTree>
</root>
"""


def py_structure(node):
    if getattr(node, "bt_id", None) == "SubTree":
        return ("SubTree", node.subtree_id, [py_structure(c) for c in node.children])
    return (node.bt_id, node.name, [py_structure(c) for c in node.children])


def client_structure(node):
    if node.registration == "SubTree":
        return ("SubTree", node.subtree_id, [client_structure(c) for c in node.children])
    return (node.registration, node.name, [client_structure(c) for c in node.children])


def expected_states(pub) -> dict[int, NodeStatus]:
    return {uid: NodeStatus(CODES.get(node.status, 0)) for node, uid in pub.uids.items()}


def test_btview_sees_the_tree_and_its_statuses():
    script = Script({"First": "RS", "Inside": "RS", "Last": "S"})
    root, tree = dora_tree(LOGIC, script)
    port = free_port_pair()
    with Groot2Publisher(root, port=port) as pub:
        client = btview_client.Groot2Client("127.0.0.1", port, timeout_ms=3000)
        try:
            model = client.fetch_tree()
            assert model.name == "Main"
            assert [client_structure(r) for r in model.roots] == [py_structure(root.decorated)]
            assert {n.uid: n.name for n in model.roots[0].walk() if n.registration != "SubTree"} == {
                uid: node.name for node, uid in pub.uids.items() if node.bt_id != "SubTree"}
            by_name = {node.name: uid for node, uid in pub.uids.items()}

            before = client.poll().statuses
            assert {s.status for s in before.values()} == {NodeStatus.IDLE}
            seen = []
            for _ in range(4):
                tree.tick()
                pub(tree)
                polled = client.poll().statuses
                assert {uid: s.status for uid, s in polled.items()} == expected_states(pub)
                seen.append(polled)
            # tick 1: First RUNNING; tick 2: First done, Inside RUNNING; tick 3: all done
            assert seen[0][by_name["First"]].status is NodeStatus.RUNNING
            assert seen[1][by_name["First"]].status is NodeStatus.SUCCESS
            assert seen[1][by_name["Inside"]].status is NodeStatus.RUNNING
            assert seen[1][by_name["Job"]].status is NodeStatus.RUNNING
            assert root.status is Status.RUNNING
            # the tree completed in tick 3 and reset its nodes: idle, remembering SUCCESS
            assert all(s.status is NodeStatus.IDLE and s.previous is NodeStatus.SUCCESS for s in seen[2].values())
            # tick 4 starts again: First RUNNING, the others still remember their SUCCESS
            assert seen[3][by_name["First"]].status is NodeStatus.RUNNING
            assert seen[3][by_name["Inside"]].previous is NodeStatus.SUCCESS

            boards = client.fetch_blackboard(["Main", "Job"])
            assert boards == {"Main": {"item": "bolt"}, "Job": {"count": 3}}
        finally:
            client.close()


def test_halted_and_skipped_nodes_are_reported_as_btcpp_does():
    xml = """<root BTCPP_format="4"><BehaviorTree ID="T">
      <ReactiveFallback name="Top">
        <Act name="Guard"/>
        <Act name="Long" _skipIf="skip == 1"/>
      </ReactiveFallback></BehaviorTree></root>"""
    script = Script({"Guard": "FFS", "Long": "R"})
    root, tree = dora_tree(xml, script)
    py_trees.blackboard.Blackboard.storage["/skip"] = 0
    with Groot2Publisher(root, port=free_port_pair()) as pub:
        uid = {node.name: u for node, u in pub.uids.items()}
        request = Requester(pub.port)
        try:
            codes = []
            for _ in range(3):
                tree.tick()
                pub(tree)
                codes.append(dict(statuses(request("S")[1])))
            # tick 1: Long RUNNING; the ReactiveFallback resets Guard, which failed: IDLE from FAILURE
            assert codes[0][uid["Long"]] == 1 and codes[0][uid["Guard"]] == 13
            # tick 3: Guard succeeds, the ReactiveFallback halts Long: IDLE from RUNNING
            assert codes[2][uid["Guard"]] == 12 and codes[2][uid["Long"]] == 11 and codes[2][uid["Top"]] == 12
            py_trees.blackboard.Blackboard.storage["/skip"] = 1
            script.scripts["Guard"] = "F"
            tree.tick()
            pub(tree)
            skipped = dict(statuses(request("S")[1]))
            assert skipped[uid["Long"]] == 11  # skipped: no status change, as in BehaviorTree.CPP
        finally:
            request.close()


def test_blackboard_values_that_json_cannot_hold_are_readable():
    @dataclasses.dataclass(frozen=True)
    class Estimate:
        center: np.ndarray
        confidence: float

    class Opaque:
        def __repr__(self):
            return "<opaque>"

    root, _tree = dora_tree(LOGIC, Script({}))
    storage = py_trees.blackboard.Blackboard.storage
    storage["/estimate"] = Estimate(np.array([1.0, 2.0, 3.0]), np.float64(0.5))
    storage["/image"] = np.zeros((100, 100))
    storage["/status"] = Status.SUCCESS
    storage["/thing"] = Opaque()
    storage["/pair"] = (1, np.int64(2))
    storage["/Job/deep"] = {"a": [np.bool_(True)]}
    with Groot2Publisher(root, port=free_port_pair()) as pub:
        request = Requester(pub.port)
        try:
            reply = request("B", b"Main;Job")
            boards = msgpack.unpackb(reply[1])
        finally:
            request.close()
    main = boards["Main"]
    assert main["estimate"] == {"__type": f"{__name__}.{Estimate.__qualname__}",
                                "center": [1.0, 2.0, 3.0], "confidence": 0.5}
    assert main["image"].startswith("array(") and main["thing"] == "<opaque>" and main["status"] == "SUCCESS"
    assert main["pair"] == [1, 2]
    assert boards["Job"] == {"deep": {"a": [True]}}
    assert readable({3: float("inf")}) == {"3": float("inf")} and readable(2**70) == str(2**70)


def test_a_client_polling_during_ticks_sees_only_whole_ticks():
    script = Script({"First": "RRS", "Inside": "RS", "Last": "RF"})
    root, tree = dora_tree(LOGIC, script)
    with Groot2Publisher(root, port=free_port_pair()) as pub:
        snapshots = {pub._status}
        replies, done = [], threading.Event()

        def poll():
            request = Requester(pub.port)
            try:
                while not done.is_set():
                    replies.append(request("S")[1])
            finally:
                request.close()

        poller = threading.Thread(target=poll)
        poller.start()
        try:
            for ticks in range(100_000):  # until the client has polled a while
                tree.tick()
                pub(tree)
                snapshots.add(pub._status)
                if ticks >= 300 and len(replies) >= 50:
                    break
        finally:
            done.set()
            poller.join(10)
    assert len(replies) >= 50 and set(replies) <= snapshots and len(snapshots) > 3


# -- the publisher's life --------------------------------------------------------------


def test_a_taken_port_is_a_one_line_error_and_close_frees_it():
    root, _tree = dora_tree(LOGIC, Script({}))
    port = free_port_pair()
    first = Groot2Publisher(root, port=port)
    try:
        with pytest.raises(GrootError, match=f"cannot bind ports {port} and {port + 1}") as info:
            Groot2Publisher(root, port=port)
        assert "\n" not in str(info.value)
    finally:
        first.close()
    first.close()  # idempotent
    Groot2Publisher(root, port=port).close()  # the ports are free again
    with pytest.raises(GrootError, match="out of range"):
        Groot2Publisher(root, port=65535)


def test_without_pyzmq_the_constructor_says_what_to_install(monkeypatch):
    code = "import sys; sys.modules['zmq'] = None; import dora_bt.groot"
    assert subprocess.run([sys.executable, "-c", code], check=False, capture_output=True, timeout=60).returncode == 0
    root, _tree = dora_tree(LOGIC, Script({}))
    monkeypatch.setitem(sys.modules, "zmq", None)
    with pytest.raises(GrootError, match=r"needs pyzmq: pip install 'dora-bt\[groot\]'"):
        Groot2Publisher(root, port=free_port_pair())


def test_requests_without_hooks_are_answered_as_btcpp_answers_them():
    root, _tree = dora_tree(LOGIC, Script({}))
    with Groot2Publisher(root, port=free_port_pair()) as pub:
        request = Requester(pub.port)
        try:
            for kind, payload, expected in [
                ("D", (), [b"[]"]),
                ("A", (), []),
                ("X", (), []),
                ("t", (), [b""]),
            ]:
                reply = request(kind, *payload, request_id=77)
                assert reply[0][:6] == struct.pack("<BBI", 2, ord(kind), 77) and len(reply[0]) == 22
                assert reply[1:] == expected
            hook = b'{"uid": 1, "position": 0}'
            assert request("R", hook) == [b"error", b"Node ID not found"]
            assert request("U", hook) == [b"error", b"Node ID not found"]
            assert request("I", hook)[0] == b"error" and b"breakpoints" in request("I", hook)[1]
            assert request("r", b"start")[0] == b"error"
            assert request("B") == [b"error", b"must be 2 parts message"]
            assert request("Z") == [b"error", b"Request not recognized"]
            assert request("S", header=b"abc") == [b"error", b"wrong request header"]
        finally:
            request.close()


# -- against BehaviorTree.CPP's own Groot2Publisher --------------------------------------

COMPARED = """
<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence name="Top">
      <Script code="x := 1; s := 'hi'; f := 2.5"/>
      <SetBlackboard value="42" output_key="y"/>
      <SubTree ID="Sub" name="Inner" door="{x}" speed="0.5"/>
      <SubTree ID="Sub"/>
      <Parallel name="Both">
        <Act name="A"/>
        <Act/>
      </Parallel>
      <RetryUntilSuccessful num_attempts="3">
        <Act name="Flaky" _description="fails once"/>
      </RetryUntilSuccessful>
      <Fallback>
        <AlwaysSuccess _post="done := true"/>
        <Sleep msec="{delay}"/>
      </Fallback>
      <Action ID="Act" name="Generic" _skipIf="x == 5"/>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Sub">
    <Sequence>
      <Script code="local := 3"/>
      <SubTree ID="Leaf" name="Deep" _autoremap="true"/>
      <Act name="B"/>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Leaf">
    <Script code="deep := local + 1"/>
  </BehaviorTree>
</root>
"""
COMPARED_SCRIPTS = {"A": "RS", "Act": "RRS", "B": "RS", "Flaky": "FS", "Generic": "RS"}
TICKS = 6


@pytest.fixture(scope="module")
def btcpp_replies():
    """What BehaviorTree.CPP's Groot2Publisher answers for COMPARED, before and after each tick."""
    bt = pytest.importorskip("behaviortreepy", reason="behaviortreepy (BehaviorTree.CPP 4.8, CPython 3.11 x86_64) is not installed")
    script = Script(COMPARED_SCRIPTS)
    letters = {"R": bt.NodeStatus.RUNNING, "S": bt.NodeStatus.SUCCESS, "F": bt.NodeStatus.FAILURE}
    factory = bt.BehaviorTreeFactory()

    def tick(node):
        return letters[script.next(node.name())]

    factory.register_simple_stateful_action("Act", tick, tick, lambda node: None)
    tree = factory.create_tree_from_text(COMPARED)
    port = free_port_pair()
    publisher = bt.Groot2Publisher(tree, port)
    replies = collect(Requester(port), lambda: tree.tick_once())
    del publisher
    return replies


def dora_replies():
    script = Script(COMPARED_SCRIPTS)
    root, tree = dora_tree(COMPARED, script)
    with Groot2Publisher(root, port=free_port_pair()) as pub:

        def tick():
            tree.tick()
            pub(tree)

        return collect(Requester(pub.port), tick)


def collect(request: Requester, tick) -> dict:
    try:
        out = {"T": request("T"), "S": [request("S")], "other": {}}
        for _ in range(TICKS):
            tick()
            out["S"].append(request("S"))
        out["B"] = request("B", b"Main;Inner;Sub::10;Inner/Deep;Sub::10/Deep;nothere")
        out["B none"] = request("B", b"nothere")
        for kind, payload in [("D", ()), ("A", ()), ("X", ()), ("t", ()), ("B", ()), ("Z", ()),
                              ("R", (b'{"uid": 1, "position": 0}',)),
                              ("U", (b'{"uid": 1, "position": 0, "desired_status": "SUCCESS", "remove_when_done": true}',))]:
            out["other"][kind] = request(kind, *payload)
        out["bad header"] = request("S", header=b"\x02S")
        out["protocol 7"] = request("S", header=struct.pack("<BBI", 7, ord("S"), 9))
        return out
    finally:
        request.close()


def canonical(element):
    """An element as comparable data: tag, attributes (unordered), children in order."""
    return (element.tag, dict(element.attrib), [canonical(c) for c in element])


def test_reply_frames_and_headers_match_btcpp(btcpp_replies):
    ours = dora_replies()
    theirs = btcpp_replies
    pairs = [("T", ours["T"], theirs["T"]), ("B", ours["B"], theirs["B"])]
    pairs += [("S", a, b) for a, b in zip(ours["S"], theirs["S"])]
    pairs += [(k, ours["other"][k], theirs["other"][k]) for k in theirs["other"]]
    pairs += [(k, ours[k], theirs[k]) for k in ("bad header", "protocol 7", "B none")]
    for what, a, b in pairs:
        assert len(a) == len(b), what
        if b[0] == b"error":
            assert a == b, what
            continue
        assert len(a[0]) == len(b[0]) == 22, what
        assert a[0][:6] == b[0][:6], what  # protocol 2, the request type, the request id echoed
        assert a[0][6:] != b[0][6:], what  # the tree UUID: random here, fixed bytes in BehaviorTree.CPP
    # the replies that carry no data are byte-equal after the header
    for kind in ("D", "A", "X", "t"):
        assert ours["other"][kind][1:] == theirs["other"][kind][1:], kind


def test_fulltree_matches_btcpp(btcpp_replies):
    ours = ET.fromstring(dora_replies()["T"][1])
    theirs = ET.fromstring(btcpp_replies["T"][1])
    assert ours.tag == theirs.tag == "root" and ours.attrib == theirs.attrib == {"BTCPP_format": "4"}
    trees = [canonical(e) for e in ours if e.tag == "BehaviorTree"]
    assert trees == [canonical(e) for e in theirs if e.tag == "BehaviorTree"]
    # the same uids in the same document order, and every node has one
    uids = [int(e.get("_uid")) for tree in ours if tree.tag == "BehaviorTree" for e in tree.iter() if e is not tree]
    assert uids == [int(e.get("_uid")) for tree in theirs if tree.tag == "BehaviorTree" for e in tree.iter() if e is not tree]
    assert sorted(uids) == list(range(1, len(uids) + 1))
    # TreeNodesModel: the models both list agree on each node's kind; BehaviorTree.CPP lists
    # its whole library, dora-bt its built-ins and the tree's own nodes
    ours_models = {e.get("ID"): e.tag for e in ours.find("TreeNodesModel")}
    theirs_models = {e.get("ID"): e.tag for e in theirs.find("TreeNodesModel")}
    used = {e.tag for e in theirs.iter()} & set(theirs_models)
    assert used <= set(ours_models)
    assert {k: ours_models[k] for k in set(ours_models) & set(theirs_models)} == {
        k: theirs_models[k] for k in set(ours_models) & set(theirs_models)}


def test_status_buffers_match_btcpp_tick_by_tick(btcpp_replies):
    ours = [reply[1] for reply in dora_replies()["S"]]
    theirs = [reply[1] for reply in btcpp_replies["S"]]
    assert len(ours[0]) == len(theirs[0]) == 3 * 24
    for tick, (a, b) in enumerate(zip(ours, theirs)):
        assert statuses(a) == statuses(b), f"after tick {tick}"
    assert len({a for a in ours}) > 3  # the statuses did change


def test_blackboards_match_btcpp(btcpp_replies):
    replies = dora_replies()
    ours, theirs = msgpack.unpackb(replies["B"][1]), msgpack.unpackb(btcpp_replies["B"][1])
    assert list(ours) == list(theirs) == ["Inner", "Inner/Deep", "Main", "Sub::10", "Sub::10/Deep"]
    assert ours == theirs
    assert ours["Main"]["delay"] is None and ours["Main"]["f"] == 2.5
    assert replies["B none"][1] == btcpp_replies["B none"][1] == b"\xc0"  # nil
    assert replies["B"][1] == btcpp_replies["B"][1]  # byte for byte: nlohmann's msgpack (2.5 as float32)


# -- a mission in the simulator ----------------------------------------------------------


def test_btview_sees_detect_door_running_in_a_simulated_mission():
    from dora_bt.runner import make_world
    from dora_bt.tree import load_tree as load_mission
    from dora_bt.tree import tick_until_done

    py_trees.blackboard.Blackboard.storage.clear()
    world = make_world("workshop")
    try:
        root = load_mission()
        tree = py_trees.trees.BehaviourTree(root)
        tree.setup(robot=world.robot)
        with Groot2Publisher(root, port=free_port_pair()) as pub:
            client = btview_client.Groot2Client("127.0.0.1", pub.port, timeout_ms=3000)
            try:
                model = client.fetch_tree()
                detect = [n.uid for n in model.roots[0].walk() if n.registration == "DetectDoor"]
                # SearchHere's and SearchAgain's, and the two BackToTheDoor instances' (the look again)
                assert len(detect) == 4
                seen = []
                tick_until_done(tree, world.robot, 2.0, post_tick=[pub, lambda _tree: seen.append(client.poll().statuses)])
                assert any(polled[detect[0]].status is NodeStatus.RUNNING for polled in seen)
                door = client.fetch_blackboard(["OpenDoor"])["OpenDoor"]["door_seen"]
                assert door["__type"] == "dora_bt.perception.estimation.DoorEstimate" and len(door["center"]) == 3
            finally:
                client.close()
    finally:
        world.close()
