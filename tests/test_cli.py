"""Bad input gets one clear error line and a non-zero exit, never a traceback, and no
recording is left behind; good input to the cheap commands works."""

import json
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from dora_bt.bt import BUILTINS
from dora_bt.tree import DEFAULT_TREE


def dora(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "dora_bt.cli", *args], capture_output=True, text=True, timeout=300, cwd=cwd
    )


def assert_clean_error(proc, *words):
    assert proc.returncode != 0
    lines = [line for line in proc.stderr.splitlines() if line.strip() and "GLFW" not in line and "warnings.warn" not in line]
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("dora-bt: error:"), lines[0]
    assert "Traceback" not in proc.stderr
    for word in words:
        assert word in lines[0], lines[0]


@pytest.fixture
def rec(tmp_path):
    path = tmp_path / "out.rrd"
    yield path
    leftovers = sorted(p.name for p in tmp_path.iterdir() if p.suffix in (".rrd", ".part"))
    assert leftovers == [], f"recording left behind: {leftovers}"


def test_malformed_xml(tmp_path, rec):
    bad = tmp_path / "bad.xml"
    bad.write_text('<root BTCPP_format="4"><BehaviorTree ID="T"><Sequence></BehaviorTree></root>')
    assert_clean_error(dora("run", str(bad), "--record", str(rec)), "malformed XML")


def test_unknown_node(tmp_path, rec):
    bad = tmp_path / "unknown.xml"
    bad.write_text(
        '<root BTCPP_format="4" main_tree_to_execute="T"><BehaviorTree ID="T">'
        '<Sequence><OpenTheDoorByMagic/></Sequence></BehaviorTree></root>'
    )
    assert_clean_error(dora("run", str(bad), "--record", str(rec)), "OpenTheDoorByMagic")


def test_missing_tree_file(tmp_path, rec):
    assert_clean_error(dora("run", str(tmp_path / "nope.xml"), "--record", str(rec)), "not found")


@pytest.mark.parametrize(
    "door,word",
    [("colour=red", "colour"), ("width=2.5", "width"), ("hinge=up", "hinge"), ("width", "key=value")],
)
def test_bad_door(door, word, rec):
    assert_clean_error(dora("run", "--door", door, "--record", str(rec)), word)


@pytest.mark.parametrize("start,word", [("3,0", "three numbers"), ("9,0,0", "distance"), ("a,b,c", "three numbers")])
def test_bad_start(start, word, rec):
    assert_clean_error(dora("run", "--start", start, "--record", str(rec)), word)


def test_bad_scene(rec):
    assert_clean_error(dora("run", "--scene", "moon", "--record", str(rec)), "moon")


def test_start_inside_an_obstacle(rec):
    # 5.2 m from the door and 2.4 m to the left puts the base on the workshop's table.
    assert_clean_error(dora("run", "--start", "5.2,2.4,0", "--record", str(rec)), "obstacle")


def test_start_too_close_to_turn(rec):
    # 4.4 m from the door and 2.4 m to the left is 0.40 m from the workshop's table: the base
    # fits, but cannot turn in place to leave (clean campaign episode 23 started so, 0.29 m
    # from a wall, and failed in NavigateToDoor).
    assert_clean_error(dora("run", "--start", "4.4,2.4,0", "--record", str(rec)), "turn in place")


def test_start_outside_the_room(rec):
    # 2 m out from the box lid and 3 m to its right is beyond the workshop's east wall: free
    # floor on the map, but not the room's (the run used to start there and fail).
    assert_clean_error(dora("run", "--scene", "door-opening", "--start", "2,-3,0", "--record", str(rec)),
                       "outside the room")


def test_bad_flag():
    proc = dora("run", "--no-such-flag")
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr


def test_nodes_model_lists_every_node_in_the_default_tree():
    proc = dora("nodes")
    assert proc.returncode == 0, proc.stderr
    model = ET.fromstring(proc.stdout)
    ids = {node.get("ID") for node in model.iter() if node.get("ID")}
    used = {elem.tag for elem in ET.parse(DEFAULT_TREE).getroot().iter("BehaviorTree") for elem in elem.iter()}
    assert used - set(BUILTINS) - {"BehaviorTree", "SubTree"} <= ids
    types = {p.get("type") for p in model.iter() if p.tag.endswith("_port")}
    assert {"double", "int", "bool", "std::string"} <= types  # every port has its type, as Groot2's model


def test_check_the_default_tree():
    proc = dora("check", str(DEFAULT_TREE))
    assert proc.returncode == 0 and "no problems" in proc.stdout, proc.stdout + proc.stderr


def write_tree(tmp_path, body: str, extra: str = "", name="t.xml"):
    path = tmp_path / name
    path.write_text(f'<root BTCPP_format="4" main_tree_to_execute="T">\n<BehaviorTree ID="T">\n{body}\n</BehaviorTree>\n{extra}</root>\n')
    return path


@pytest.mark.parametrize(
    "body,extra,words",
    [
        ('<SubTree ID="T"/>', "", ["t.xml:3", "includes itself"]),
        ("<AlwaysSuccess/>", '<include path="missing.xml"/>\n', ["t.xml:5", "missing.xml", "no such file"]),
        ('<Script code="x := := 1"/>', "", ["t.xml:3:", "script syntax error"]),
        ("<Sequence/>", "", ["t.xml:3", "<Sequence> takes 1 or more children"]),
        ('<Repeat num_cycles="many"><AlwaysSuccess/></Repeat>', "", ["t.xml:3", "'many' is not an integer"]),
    ],
)
def test_bad_trees_get_one_line_and_no_recording(tmp_path, rec, body, extra, words):
    tree = write_tree(tmp_path, body, extra)
    proc = dora("run", str(tree), "--record", str(rec))
    assert proc.returncode == 2
    assert_clean_error(proc, *words)
    check = dora("check", str(tree))
    assert check.returncode == 2 and all(w in check.stdout for w in words), check.stdout


def test_negative_seed(rec):
    assert_clean_error(dora("run", "--seed", "-5", "--record", str(rec)), "--seed", "integer >= 0")


@pytest.mark.parametrize(
    "source,words",
    [
        ("import no_such_package_xyz\n", ["broken.py", "ModuleNotFoundError", "no_such_package_xyz"]),
        ("def f(:\n", ["broken.py", "SyntaxError", "line 1"]),
        ("x = 1 / 0\n", ["broken.py", "ZeroDivisionError", "line 1"]),
        ("x = 1\n", ["broken.py", "defines no py_trees behaviour"]),
    ],
)
def test_broken_user_module(tmp_path, rec, source, words):
    module = tmp_path / "broken.py"
    module.write_text(source)
    assert_clean_error(dora("run", "--nodes", str(module), "--record", str(rec)), *words)
    assert_clean_error(dora("nodes", "--nodes", str(module)), *words)


def test_the_readme_user_node_runs_in_a_mission(tmp_path):
    """The README's user node gets the Robot through setup(robot=...) and acts through it."""
    readme = (DEFAULT_TREE.parent.parent / "README.md").read_text()
    code = readme.split("```python\n# my_nodes.py\n", 1)[1].split("```", 1)[0]
    module = tmp_path / "my_nodes.py"
    module.write_text(code)
    tree = write_tree(tmp_path, '<Wait seconds="1.5"/>')
    proc = dora("run", str(tree), "--nodes", str(module), "--no-record", "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["status"] == "SUCCESS" and not out["door_opened"]
    assert "the door was not opened" in out["reason"]
    assert 1.5 <= out["sim_time_s"] <= 1.6


def test_a_tree_that_fails_names_the_node_and_its_feedback(tmp_path):
    tree = write_tree(tmp_path, '<Sequence><AlwaysSuccess/><SubTree ID="Look" name="LookAround"/></Sequence>',
                      '<BehaviorTree ID="Look"><Timeout name="Patience" msec="500"><Sleep msec="5000"/></Timeout></BehaviorTree>\n')
    proc = dora("run", str(tree), "--no-record", "--json")
    assert proc.returncode == 1, proc.stderr
    out = json.loads(proc.stdout)
    assert out["status"] == "FAILURE" and out["failed_node"] == "LookAround/Patience"
    assert out["reason"] == "LookAround/Patience: time limit of 0.5 s reached"
    assert out["door_opened"] is False and out["max_door_angle_deg"] < 1.0


def test_scene_picture(tmp_path):
    out = tmp_path / "scene.png"
    proc = dora("scene", "--scene", "door-detect", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    import cv2

    image = cv2.imread(str(out))
    assert image.shape == (480, 1280, 3)
    assert image.std() > 10  # a picture, not a blank
