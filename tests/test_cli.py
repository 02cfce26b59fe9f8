"""Bad input gets one clear error line and a non-zero exit, never a traceback, and no
recording is left behind; good input to the cheap commands works."""

import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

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
    builtins = {"BehaviorTree", "Sequence", "Fallback", "Retry", "Inverter", "SubTree"}
    assert used - builtins <= ids


def test_scene_picture(tmp_path):
    out = tmp_path / "scene.png"
    proc = dora("scene", "--scene", "door-detect", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    import cv2

    image = cv2.imread(str(out))
    assert image.shape == (480, 1280, 3)
    assert image.std() > 10  # a picture, not a blank
