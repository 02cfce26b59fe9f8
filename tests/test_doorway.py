"""trees/open_and_pass.xml: through the doorway after the opening (real physics, real ticks)."""

import numpy as np
import pytest

from dora_bt.behaviours.doorway import HoldDoor
from dora_bt.interface import Wrench
from dora_bt.runner import run_mission
from dora_bt.tree import TREES_DIR
from dora_bt.world import DoorSpec

PASS_TREE = TREES_DIR / "open_and_pass.xml"


def test_a_push_door_with_a_closer_is_held_open_while_the_base_passes():
    out = run_mission(PASS_TREE, door=DoorSpec(opens="push", closer=4.0))
    assert out["status"] == "SUCCESS", out["reason"]
    assert out["passed_through"] is True  # the whole footprint past the wall's far face, by truth
    assert out["base_contact_ticks"] == 0
    assert out["clearance_min_m"] > 0.03
    assert out["peak_force_n"] <= 80.0


def test_a_pull_door_that_stays_open_is_let_go_and_passed():
    out = run_mission(PASS_TREE, door=DoorSpec(opens="pull", closer=0.0))
    assert out["status"] == "SUCCESS", out["reason"]
    assert out["passed_through"] is True
    assert out["base_contact_ticks"] == 0
    assert out["clearance_min_m"] > 0.03
    assert out["door_angle_deg"] > 85.0  # it stayed where the robot let it go


def test_a_pull_door_whose_closer_slams_it_shut_is_let_go_clear_of_the_base_and_fails_naming_it():
    # 4 N m/rad x 1.6 rad against 0.5 N m of friction and 2 N m s/rad of damping: shut in 1.5 s,
    # out of the wrist camera's patch before the hand had backed off. The base stands outside the
    # leaf's swing. (With a first depth taken for the face, the base drove into the closed door.)
    out = run_mission(PASS_TREE, door=DoorSpec(opens="pull", closer=4.0))
    assert out["status"] == "FAILURE"
    assert "swings shut when let go" in out["reason"], out["reason"]
    assert out["passed_through"] is False
    assert out["base_contact_ticks"] == 0
    assert out["door_angle_deg"] < out["max_door_angle_deg"] - 10.0  # let go, closing clear of the robot


# open_and_pass campaign seed 71, episode 9: a 0.73 m push door, 5.5 cm beside the base in the
# doorway. The base carried the shoulder along the held leaf and the upper arm came onto it (the
# arm-only IK's collision rows, as mink bounds them, stopped only the arm's own approach).
NARROW_PUSH = (
    "--scene random --seed 693452805 --start=3.062345844893449,1.6396891905518594,1.9730299451588618 "
    "--door width=0.7342443967148498 --door height=1.9166599076533017 --door "
    "thickness=0.04142890953528476 --door mass=12.742759974973684 --door hinge=right --door "
    "opens=push --door handle_height=1.061643490166097 --door handle_length=0.13189199518746733 "
    "--door damping=24.279818318756007 --door friction=7.454797223928201 --door "
    "closer=3.6418806204975915 --door latch=true --door release_angle=0.3807005552864754 --door "
    "lever_stiffness=0.4405352484484542 --look "
    "wall=0.8153618505763799,0.8143004200186306,0.7347601757361335 --look "
    "casing=0.5639566419755501,0.4326156860820869,0.726071629227055 --look "
    "leaf=0.29111949006141147,0.5066152006065218,0.4976667836742542 --look "
    "handle=0.4449042167043451,0.15433958889307156,0.11969449378744915 --noise "
    "depth_k=0.013063308530860459"
)


def _run_cli(capsys, args: str, tree=PASS_TREE) -> dict:
    """``dora-bt run TREE ARGS --json``, as a campaign's rerun command; its outcome."""
    import json

    from dora_bt import cli

    cli.main(["run", str(tree), *args.split(), "--no-record", "--json"])
    return json.loads(capsys.readouterr().out)


def test_the_arm_keeps_off_a_narrow_push_door_held_while_the_base_passes(capsys, tmp_path):
    # Its hinge's friction holds this leaf open when let go: PassThrough's hold="true" holds it.
    held = tmp_path / "open_and_pass_held.xml"
    text = PASS_TREE.read_text()
    assert '<PassThrough name="PassThrough"' in text
    held.write_text(text.replace('<PassThrough name="PassThrough"', '<PassThrough name="PassThrough" hold="true"'))
    out = _run_cli(capsys, NARROW_PUSH, tree=held)
    assert out["status"] == "SUCCESS", out["reason"]
    assert out["passed_through"] is True and out["base_contact_ticks"] == 0
    assert out["peak_force_n"] <= 80.0


# open_and_pass campaign seed 79, episode 34: a pull door let go with its lever pressed. The lever
# sprang up, the leaf swung on to its stop, out of the wrist camera's view, and the node waited for
# its 90 s timeout (the watch's clock started at the first depth seen; since then it fails in 1.5 s,
# "cannot see the leaf"). With the lever turned back up before letting go, the leaf stays in view,
# and stays open.
LEAF_OUT_OF_VIEW = (
    "--scene random --seed 4050427584 "
    "--start=2.456552300533147,-1.6654811291635632,-2.6442355262620523 --door width=1.08096654303738 "
    "--door height=2.1763654581129606 --door thickness=0.03881898138528901 --door "
    "mass=12.718907630337693 --door hinge=right --door opens=pull --door "
    "handle_height=0.910519902927716 --door handle_length=0.14183912700045329 --door "
    "damping=10.927224675238612 --door friction=1.2759949091077571 --door closer=0.3770398324711932 "
    "--door latch=true --door release_angle=0.5908456313503907 --door "
    "lever_stiffness=4.1700001850804105 --look "
    "wall=0.7969069076520484,0.8750191142722048,0.7188167030405708 --look "
    "casing=0.7682554622319657,0.43917568160878384,0.9192072618755525 --look "
    "leaf=0.6133318612983233,0.16759618103855442,0.25186299668796164 --look "
    "handle=0.41850199936161236,0.15828024848129396,0.5357107971256717 --noise "
    "depth_k=0.014613238887296723"
)


def test_a_pull_leaf_let_go_with_its_lever_turned_up_first_stays_in_view_and_is_passed(capsys):
    out = _run_cli(capsys, LEAF_OUT_OF_VIEW)
    assert out["status"] == "SUCCESS", out["reason"]
    assert out["passed_through"] is True and out["base_contact_ticks"] == 0


class _Clock:
    time = 0.0


@pytest.mark.parametrize("push", [False, True])
def test_a_leaf_the_camera_does_not_see_after_letting_go_ends_the_watch_in_its_time(push):
    """The watch's clock runs from its start, not from the first depth seen."""
    from dora_bt.behaviours.base import Status
    from dora_bt.behaviours.doorway import PassThrough

    node = PassThrough.__new__(PassThrough)
    node.robot, node.push, node.events = _Clock(), push, []
    node.robot.command_base = lambda v, w: None
    node._face_depth = lambda: None  # nothing in the patch the camera watches
    node._watch, node._t_watch, node._phase = [], 0.0, "watching"
    status = Status.RUNNING
    while status == Status.RUNNING and node.robot.time < 10.0:
        node.robot.time += 0.05
        status = node._update_watching()
    assert status == Status.FAILURE
    assert node.robot.time == pytest.approx(PassThrough.WATCH_S, abs=0.06)
    assert "cannot see the leaf from the hand after letting go" in node._error


@pytest.mark.parametrize("push", [False, True])
def test_a_first_depth_far_beyond_the_face_let_go_of_ends_the_watch_at_once(push):
    """A leaf that swung out of the camera's patch while the hand let go (a low-damped closer
    slammed a pull leaf shut in 1.5 s) is not taken for one that stays: the patch then sees
    the far wall, steady, and the base drove into the closed door."""
    from dora_bt.behaviours.base import Status
    from dora_bt.behaviours.doorway import PassThrough

    node = PassThrough.__new__(PassThrough)
    node.robot, node.push, node.events = _Clock(), push, []
    node.robot.command_base = lambda v, w: None
    node._watch, node._t_watch, node._phase = [], 0.0, "watching"
    node._face_depth = lambda: 4.9  # the wall beyond, not the face 0.3 m off the hand
    node._base_outside_swing = lambda: False  # (outside it, a pull leaf is caught from its doorway face)
    node.robot.time = 0.05
    assert node._update_watching() == Status.FAILURE
    assert ("swings shut" if not push else "moves away") in node._error
    node._phase, node._watch = "watching", []
    node._face_depth = lambda: PassThrough.WATCH_BACKOFF + 0.07  # the face, where it was let go
    assert node._update_watching() == Status.RUNNING


def test_a_pull_leaf_that_swings_shut_when_let_go_with_the_base_outside_its_swing_is_caught_from_its_face():
    from dora_bt.behaviours.base import Status
    from dora_bt.behaviours.doorway import PassThrough

    for depth in (PassThrough.WATCH_BACKOFF + 0.5, None):  # swung out of the patch, or moving away
        node = PassThrough.__new__(PassThrough)
        node.robot, node.push, node.events, node._face = _Clock(), False, [], False
        node.robot.command_base = lambda v, w: None
        node._watch, node._t_watch, node._phase = [], 0.0, "watching"
        node._base_outside_swing = lambda: True
        node._start_settling = lambda: setattr(node, "_phase", "settling")
        depths = iter([PassThrough.WATCH_BACKOFF + 0.01 * k for k in range(40)])
        node._face_depth = (lambda: depth) if depth is not None else (lambda: next(depths))
        status = Status.RUNNING
        while status == Status.RUNNING and node._phase == "watching":
            node.robot.time += 0.05
            status = node._update_watching()
        assert status == Status.RUNNING
        assert node._phase == "settling" and node._face
        assert "letting it come to rest, to catch it from its doorway face" in node.events[-1]


@pytest.mark.parametrize("rate, room, fails", [(0.003, 0.05, True), (0.003, 0.12, False), (0.0005, 0.05, False)])
def test_a_pull_leaf_that_creeps_shut_faster_than_the_room_beside_the_base_allows_fails(rate, room, fails):
    """A leaf whose closer beats its friction by little creeps shut (2.7-4.4 mm/s: two 0.72 m
    leaves touched the base as it passed, open_and_pass seed 119, episodes 0 and 38). Over the
    ``PASS_S`` the pass takes, the creep must stay within the room beside the base."""
    from dora_bt.behaviours.base import Status
    from dora_bt.behaviours.doorway import PassThrough

    class Robot(_Clock):
        def odometry(self):
            raise AssertionError("passed: the node went on to drive through")

    node = PassThrough.__new__(PassThrough)
    node.robot, node.push, node.events, node.lateral_room = Robot(), False, [], room
    node.robot.command_base = lambda v, w: None
    node._watch, node._t_watch, node._phase = [], 0.0, "watching"
    node._face_depth = lambda: PassThrough.WATCH_BACKOFF + 0.07 + rate * node.robot.time  # moving away: closing
    status = Status.RUNNING
    try:
        while status == Status.RUNNING:
            node.robot.time += 0.05
            status = node._update_watching()
    except AssertionError:
        assert not fails
        return
    assert fails and status == Status.FAILURE
    assert "creeps shut" in node._error and f"{rate * 1000:.1f} mm/s" in node._error


# open_and_pass campaign seed 79, episode 32: a pull door whose hinge's friction (7.3 N m) holds
# it against its closer (6.8 N m at 90 deg), read as pulling the lever 3 N towards closing, and held
# open. Near the wrist's bias, with the base outside the leaf's swing, it is now let go and watched.
FRICTION_HELD = (
    "--scene random --seed 1792516741 "
    "--start=3.2889672170619626,-0.38799935297693855,0.1794648253887523 --door "
    "width=1.1419940915610662 --door height=1.9448592632888255 --door thickness=0.04163051135038433 "
    "--door mass=56.268311290721336 --door hinge=right --door opens=pull --door "
    "handle_height=0.8654428067078934 --door handle_length=0.10102675339517933 --door "
    "damping=39.77802780184525 --door friction=7.284709054345181 --door closer=4.3246532145726135 "
    "--door latch=true --door release_angle=0.6761295688667632 --door "
    "lever_stiffness=4.42143425872387 --look "
    "wall=0.869813136688107,0.7627969954236293,0.7062659660046474 --look "
    "casing=0.63248023502006,0.5297059556239903,0.3564153127080056 --look "
    "leaf=0.22801333413081942,0.45395203396389117,0.7336096993264487 --look "
    "handle=0.4469967682291195,0.7301089301137872,0.11219263678687524 --noise "
    "depth_k=0.007460033294318659"
)


def test_a_leaf_that_pulls_the_lever_little_is_let_go_and_watched_from_outside_its_swing(capsys):
    out = _run_cli(capsys, FRICTION_HELD)
    assert out["status"] == "SUCCESS", out["reason"]
    assert out["passed_through"] is True and out["base_contact_ticks"] == 0


def test_the_default_mission_has_no_passage_figures():
    out = run_mission(door=DoorSpec(opens="push"), time_limit=1.0)
    assert "passed_through" not in out


def _wrench(f):
    return Wrench(np.asarray(f, dtype=float), np.zeros(3), np.eye(3), 0.0)


def test_the_hold_gives_way_along_the_leaf_but_not_across_it():
    T = np.eye(4)
    hold = HoldDoor(T, gain=0.002, tare_samples=3)
    hold.across = np.array([1.0, 0.0, 0.0])
    for _ in range(3):
        hold.update(0.0, T, _wrench([5.0, 5.0, 0.0]), 0.01)  # tared: the load when the hold began
    for _ in range(200):
        goal, whole_body = hold.update(0.0, T, _wrench([25.0, 25.0, 0.0]), 0.01)
    assert not whole_body
    give = goal[:3, 3]
    assert give[0] == pytest.approx(0.0, abs=1e-12)  # across the leaf: the closer's push is held
    assert 0.07 < give[1] < 0.081  # along it: 20 N x 0.002 m/(N s) x 2 s, less the filter's lag
    for _ in range(5000):
        goal, _ = hold.update(0.0, T, _wrench([25.0, 25.0, 0.0]), 0.01)
    assert np.linalg.norm(goal[:3, 3]) == pytest.approx(hold.max_give)



def test_the_hold_turns_about_the_hinge_at_its_rate_and_stops_where_the_leaf_resists():
    T = np.eye(4)
    T[:3, 3] = [0.9, 0.0, 1.0]  # the hand 0.9 m from a hinge at the origin
    hold = HoldDoor(T, tare_samples=1)
    hold.across = np.array([0.0, 1.0, 0.0])
    hold.turn(np.array([0.0, 0.0, 1.0]), np.deg2rad(10.0), np.deg2rad(8.0))
    hold.update(0.0, T, _wrench([0.0, 0.0, 0.0]), 0.01)  # the tare
    angles = [0.0]
    for _ in range(100):  # 1 s
        goal, _ = hold.update(0.0, T, _wrench([0.0, 0.0, 0.0]), 0.01)
        angles.append(np.rad2deg(np.arctan2(goal[1, 3], goal[0, 3])))
    rates = np.diff(angles) / 0.01  # deg/s
    assert rates[0] < 0.2  # from rest: a heavy leaf started at 8 deg/s read 40 N of inertia
    assert rates.max() == pytest.approx(8.0, abs=1e-6) and np.all(np.diff(rates[:70]) >= -1e-9)  # up to the rate
    # 1 s: 0.75 s up to 8 deg/s (3 deg), 0.25 s at it (2 deg)
    assert angles[-1] == pytest.approx(5.0, abs=0.1)
    assert np.linalg.norm(goal[:2, 3]) == pytest.approx(0.9)  # on the arc, not the chord
    np.testing.assert_allclose(hold.across, [-np.sin(np.deg2rad(angles[-1])), np.cos(np.deg2rad(angles[-1])), 0.0],
                               atol=1e-9)
    for _ in range(150):
        goal, _ = hold.update(0.0, T, _wrench([0.0, 0.0, 0.0]), 0.01)
        angles.append(np.rad2deg(np.arctan2(goal[1, 3], goal[0, 3])))
    assert hold.sweep_left == 0.0
    assert angles[-1] == pytest.approx(10.0, abs=1e-6)  # no further
    steps = np.diff(angles)
    assert steps[steps > 1e-9][-1] < 8.0 * 0.01 * 0.2  # slowed down to stop there
    assert 195 <= np.count_nonzero(steps > 1e-9) <= 205  # 2 s: 0.75 up, 0.5 at the rate, 0.75 down

    resisted = HoldDoor(T, tare_samples=1)
    resisted.turn(np.array([0.0, 0.0, 1.0]), np.deg2rad(10.0), np.deg2rad(8.0))
    resisted.update(0.0, T, _wrench([0.0, 0.0, 0.0]), 0.01)
    for _ in range(50):
        resisted.update(0.0, T, _wrench([0.0, -60.0, 0.0]), 0.01)  # the leaf at its stop
    assert resisted.sweep_left == 0.0 and resisted.sweep_stopped > resisted.sweep_force
    assert resisted.tripped is None  # 60 N: under the force limit (none set)

# open_and_pass campaign seed 85, episode 26: a 0.72 m push door that its hinge's friction (5.5 N m)
# holds against its closer (3.4 N m at 95 deg). Held, the arm fell 5 cm off the handle as the base
# passed it; let go, with the arm folded, the base passes with 6 cm on either side.
NARROW_FRICTION_HELD_PUSH = (
    "--scene random --seed 1168549335 --start=3.2263388499983945,-0.7233149832720573,2.4038959002343967 "
    "--door width=0.7161322378249142 --door height=2.2637928508397427 --door thickness=0.05877234874345749 "
    "--door mass=19.35109562469335 --door hinge=right --door opens=push --door handle_height=1.0761428920043368 "
    "--door handle_length=0.13775350203207284 --door damping=48.049143794161644 --door friction=5.509102756358752 "
    "--door closer=2.053134517290374 --door latch=true --door release_angle=0.23786836054370802 "
    "--door lever_stiffness=1.5710793723329552 --look wall=0.8301498639659034,0.7774921957919139,0.7861991039267222 "
    "--look casing=0.805973903339803,0.4854815410751787,0.32692002517580887 "
    "--look leaf=0.39502948168178786,0.6274016375090319,0.6302570209174136 "
    "--look handle=0.12370796356760944,0.5155616990329931,0.24512811287445124 --noise depth_k=0.013886024100402412"
)


def test_a_narrow_push_door_that_stays_open_is_let_go_and_passed_with_the_arm_folded(capsys):
    out = _run_cli(capsys, NARROW_FRICTION_HELD_PUSH)
    assert out["status"] == "SUCCESS", out["reason"]
    assert out["passed_through"] is True and out["base_contact_ticks"] == 0
    assert out["door_angle_deg"] > 85.0  # it stayed where the robot let it go


# open_and_pass campaign seed 83, episode 5: a 1.05 m push door whose closer (8.7 N m at 95 deg)
# beats its hinge's friction (7.3 N m) by little: the lever read +1.9 N, and the leaf swung shut
# when let go. The hand goes back, pushes it open again, takes the lever and holds it.
SWINGS_SHUT_PUSH = (
    "--scene random --seed 697412311 --start=2.0989540683638115,1.1676460353140512,1.981067453951817 "
    "--door width=1.049213913522937 --door height=1.9953370454602954 --door thickness=0.04230536842557869 "
    "--door mass=5.601798367871329 --door hinge=right --door opens=push --door handle_height=1.161447090086318 "
    "--door handle_length=0.13306903038527376 --door damping=22.020781671913902 --door friction=7.274316246354548 "
    "--door closer=5.259798678925915 --door latch=true --door release_angle=0.6301044904847998 "
    "--door lever_stiffness=2.479051923219971 --look wall=0.7494758955538101,0.7031652833653737,0.7891213314405541 "
    "--look casing=0.958525639105805,0.5289339619306237,0.8921139011600583 "
    "--look leaf=0.5937427675240862,0.653482485563373,0.3495135978835323 "
    "--look handle=0.1868408250843056,0.746566058614316,0.5012005357219779 --noise depth_k=0.012512522429078795"
)


def test_a_push_door_that_swings_shut_when_let_go_is_taken_again_and_held(capsys):
    out = _run_cli(capsys, SWINGS_SHUT_PUSH)
    assert out["status"] == "SUCCESS", out["reason"]
    assert out["passed_through"] is True and out["base_contact_ticks"] == 0
    assert out["peak_force_n"] <= 80.0


# open_and_pass campaign seed 109, episode 18: a 0.71 m push door with a closer, held while the
# base passes. The arm came to its reach 5 cm short of the goal (the elbow straight, the hand
# 2.4 cm behind its hold) and the hold tripped the force limit at 81 N, the base already 6.5 cm
# outside the leaf's swing. The hand now lets go there.
REACH_PUSH = (
    "--scene random --seed 1187815392 --start=3.1119697545496887,1.3043291655789218,-1.1147132253323604 "
    "--door width=0.7139337004745677 --door height=2.0166423804794444 --door thickness=0.05342580887242977 "
    "--door mass=40.90187767223275 --door hinge=right --door opens=push --door handle_height=1.1714401399790133 "
    "--door handle_length=0.13697952147397108 --door damping=2.8908231177658115 --door friction=7.143536395747505 "
    "--door closer=4.39110035045761 --door latch=true --door release_angle=0.3319940422244754 "
    "--door lever_stiffness=1.7856617816689573 --look wall=0.8829778338817463,0.8915600721893036,0.8440377961061861 "
    "--look casing=0.31024580026396176,0.6699398305333759,0.7651997921903265 "
    "--look leaf=0.8357470957260982,0.6090767911571274,0.22467853723282696 "
    "--look handle=0.19536082143720723,0.2560667795105758,0.6317957017401238 --noise depth_k=0.01081146114200376"
)


def test_a_held_push_door_is_let_go_where_the_arm_reaches_its_limit_outside_the_leafs_swing(capsys):
    out = _run_cli(capsys, REACH_PUSH)
    assert out["status"] == "SUCCESS", out["reason"]
    assert out["passed_through"] is True and out["base_contact_ticks"] == 0
    assert out["peak_force_n"] <= 60.0  # the hold read 59 N and rising when the arm ran out of reach


# open_and_pass campaign seed 103, episode 35: a 54 kg push leaf with a closer, 38 N m s/rad of
# damping and 6.5 N m of friction. Turned wider at 8 deg/s from rest, its inertia read 40 N at
# the hand within 0.1 s, the turn stopped at 95 deg as though the leaf had met its stop, and the
# arm lost the handle as the base passed it. Started from rest, the turn takes it to 104 deg.
HEAVY_PUSH = (
    "--scene random --seed 811850464 --start=3.4167237951652294,0.7959744575691325,-1.391676814629136 "
    "--door width=0.7465547076550917 --door height=2.0404611838927473 --door thickness=0.05679925420276388 "
    "--door mass=54.20966222375487 --door hinge=left --door opens=push --door handle_height=0.8891954427438141 "
    "--door handle_length=0.14445827593622362 --door damping=38.450664087872326 --door friction=6.549338590184903 "
    "--door closer=4.118737727794516 --door latch=true --door release_angle=0.6648322159479427 "
    "--door lever_stiffness=0.5133630509081204 --look wall=0.7437488609400641,0.774163775359089,0.8868763772483597 "
    "--look casing=0.5421617937165099,0.37028670147334564,0.49907287902390013 "
    "--look leaf=0.5261804137478131,0.7953212642423172,0.20478516284235815 "
    "--look handle=0.725695582872603,0.6738626345305204,0.5872096787982363 --noise depth_k=0.012942726556076357"
)


def test_a_heavy_push_leaf_held_open_is_turned_wider_from_rest_and_passed(capsys):
    out = _run_cli(capsys, HEAVY_PUSH)
    assert out["status"] == "SUCCESS", out["reason"]
    assert out["passed_through"] is True and out["base_contact_ticks"] == 0
    assert out["max_door_angle_deg"] > 100.0  # turned wider, not held where the opening left it
    assert out["peak_force_n"] <= 80.0


# open_and_pass campaign seed 113, episode 3: a 0.73 m, 50 kg push door with a closer, held while
# the base passes. Past the hand the arm swung its shoulder through a singularity; the arm-only
# IK's rows for the casing stopped the forearm 2 cm off it, the hand was wrenched on the lever and
# the hold tripped at 86 N (a peak of 89.8 N: over the 88 N a campaign counts as an excess).
# HoldDoor keeps the arm off the leaf alone; the arm swings past touching nothing but the lever.
CASING_PUSH = (
    "--scene random --seed 3324872545 --start=2.884112224007254,-0.9856061166316041,0.11038242075531768 "
    "--door width=0.7280507103031748 --door height=2.2622492911146366 --door thickness=0.04919747274614328 "
    "--door mass=50.14256596739536 --door hinge=right --door opens=push --door handle_height=1.0307419674057183 "
    "--door handle_length=0.16192089174722107 --door damping=23.189847729885333 --door friction=1.550092811876922 "
    "--door closer=2.964349122822217 --door latch=true --door release_angle=0.49533426170782147 "
    "--door lever_stiffness=4.166187021076507 --look wall=0.8838018294522563,0.8124229317157728,0.7730749029543115 "
    "--look casing=0.6980637207473734,0.6784025269060304,0.9687052111149461 "
    "--look leaf=0.42169335864432056,0.40344141833469616,0.5526309118666304 "
    "--look handle=0.12184168992249761,0.6563362710157268,0.7878099711886961 --noise depth_k=0.012266491381894626"
)


def test_a_held_push_leaf_is_passed_with_the_arm_kept_off_the_leaf_but_not_the_casing(capsys):
    out = _run_cli(capsys, CASING_PUSH)
    assert out["status"] == "SUCCESS", out["reason"]
    assert out["passed_through"] is True and out["base_contact_ticks"] == 0
    assert out["peak_force_n"] <= 60.0


@pytest.mark.parametrize("angle", [0.0, 0.4, 0.65])
def test_the_lever_rest_pose_turns_the_hand_about_the_spindle_until_the_bar_is_level(angle):
    """A push door open 95 deg, the hand on its lever pressed ``angle`` rad (as Unlatch turns
    it: about the spindle axis, the gripper rolling with the bar)."""
    from dora_bt.behaviours.doorway import PassThrough
    from dora_bt.skills.target import DoorTarget, _rotation

    closed = DoorTarget(p_handle_world=[0.8, 0.0, 1.0], lever_dir_world=[-1.0, 0.0, 0.0], n_open_world=[0.0, 1.0, 0.0],
                        p_hinge_world=[0.0, 0.0, 1.0], opens="push", handle_length=0.14)
    target = closed._opened_by(np.deg2rad(95.0))
    axis = np.cross([0.0, 0.0, 1.0], target.lever_dir_world)  # Unlatch's spindle axis (the leaf normal)
    spindle = target.spindle_world
    R = _rotation(axis / np.linalg.norm(axis), angle)
    rest = target.grasp_pose(yaw=np.deg2rad(30.0))
    pressed = np.eye(4)
    pressed[:3, :3] = R @ rest[:3, :3]
    pressed[:3, 3] = spindle + R @ (rest[:3, 3] - spindle)
    if angle:
        assert pressed[2, 3] < rest[2, 3] - 0.02  # free end down
    node = PassThrough.__new__(PassThrough)
    node.hinge, node.handle_length = np.array([0.0, 0.0]), 0.14
    got = node._lever_rest_pose(pressed)
    np.testing.assert_allclose(got[:3, 3], rest[:3, 3], atol=1e-9)
    np.testing.assert_allclose(got[:3, :3], rest[:3, :3], atol=1e-9)
