"""Faults the simulated world injects: a named, typed model shared by ``dora-bt run --fault
NAME[:key=value,...]`` and campaign specs.

A fault changes what the world does or what its sensors report; it never tells a
behaviour anything. The robot has to notice it the way a real one would: black frames,
a silent or jumping force sensor, a lever that stops at its end stop while the door does
not give, a door that stops moving, odometry that disagrees with what the camera sees.
Each fault states the outcome a correct mission reaches (``expected``): recovered
(SUCCESS), or a safe FAILURE whose reason names the fault as the robot perceived it.

Times are seconds of simulated time from the start of the run; angles are degrees of the
door's opening.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import ClassVar

from ..errors import InvalidSpec, UnknownName


@dataclass(frozen=True)
class Fault:
    """Base of the faults: frozen parameters with defaults, validated on creation."""

    name: ClassVar[str] = ""
    expected: ClassVar[str] = "SUCCESS"  # or "FAILURE: <what the robot perceived>"
    ranges: ClassVar[dict] = {}

    def __post_init__(self):
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            lo, hi = self.ranges.get(f.name, (0.0, float("inf")))
            if not lo <= value <= hi:
                raise InvalidSpec(f"fault {self.name}", f.name, value, f"a number in [{lo:g}, {hi:g}]")

    def describe(self) -> str:
        """The fault as ``--fault`` takes it: ``name:key=value,...``."""
        values = ",".join(f"{f.name}={getattr(self, f.name):g}" for f in dataclasses.fields(self))
        return f"{self.name}:{values}" if values else self.name


@dataclass(frozen=True)
class CameraBlackout(Fault):
    """The wrist camera delivers black frames and no depth for ``duration`` s from ``start``."""

    name: ClassVar[str] = "camera_blackout"
    expected: ClassVar[str] = "SUCCESS (the robot waits for the camera and looks again)"
    start: float = 0.0
    duration: float = 3.0
    ranges: ClassVar[dict] = {"start": (0.0, 600.0), "duration": (0.0, 60.0)}


@dataclass(frozen=True)
class DepthDropout(Fault):
    """A fraction ``rate`` of the depth pixels read 0 (no return), all run long."""

    name: ClassVar[str] = "depth_dropout"
    expected: ClassVar[str] = "SUCCESS (perception fits planes to the depth that is left)"
    rate: float = 0.3
    ranges: ClassVar[dict] = {"rate": (0.0, 0.9)}


@dataclass(frozen=True)
class FtBiasStep(Fault):
    """The F/T sensor's force reading jumps by ``force`` N (along the sensor's z) at ``at`` s."""

    name: ClassVar[str] = "ft_bias_step"
    expected: ClassVar[str] = ("SUCCESS (a step of 25 N or more, flat before and after, is tared away; a smaller one "
                               "stays inside the force limit's margin) or FAILURE: force limit (a safe stop)")
    at: float = 20.0
    force: float = 30.0
    ranges: ClassVar[dict] = {"at": (0.0, 600.0), "force": (0.0, 60.0)}


@dataclass(frozen=True)
class FtSpikes(Fault):
    """Single-sample force spikes of ``magnitude`` N, ``rate`` per second, from ``start`` s."""

    name: ClassVar[str] = "ft_spikes"
    expected: ClassVar[str] = "SUCCESS (single-sample spikes are rejected)"
    rate: float = 2.0
    magnitude: float = 60.0
    start: float = 0.0
    ranges: ClassVar[dict] = {"rate": (0.0, 50.0), "magnitude": (0.0, 300.0), "start": (0.0, 600.0)}


@dataclass(frozen=True)
class FtDead(Fault):
    """The F/T sensor stops: its readings freeze at the last value from ``at`` s on."""

    name: ClassVar[str] = "ft_dead"
    expected: ClassVar[str] = "FAILURE: F/T sensor silent"
    at: float = 0.0
    ranges: ClassVar[dict] = {"at": (0.0, 600.0)}


@dataclass(frozen=True)
class GraspSlip(Fault):
    """The lever bar's friction drops to ``friction`` once the door passes ``angle`` deg, for
    ``duration`` s (a greasy bar, wiped by the slip)."""

    name: ClassVar[str] = "grasp_slip"
    expected: ClassVar[str] = "SUCCESS (the lost grasp is seen and the robot grasps again) or FAILURE: grasp lost"
    angle: float = 30.0
    friction: float = 0.05
    duration: float = 2.0
    ranges: ClassVar[dict] = {"angle": (0.0, 85.0), "friction": (0.0, 2.0), "duration": (0.0, 600.0)}


@dataclass(frozen=True)
class LockedDoor(Fault):
    """The latch never releases, whatever the lever does."""

    name: ClassVar[str] = "locked_door"
    expected: ClassVar[str] = "FAILURE: latch did not release"


@dataclass(frozen=True)
class BlockedDoor(Fault):
    """An obstacle behind the leaf stops the door at ``angle`` deg. ``stiffness`` (N/m) is its
    contact's: 5 kN/m is a box of things or a padded stop; a steel post is 1e6."""

    name: ClassVar[str] = "blocked_door"
    expected: ClassVar[str] = "FAILURE: door blocked"
    angle: float = 40.0
    stiffness: float = 5000.0
    ranges: ClassVar[dict] = {"angle": (5.0, 85.0), "stiffness": (500.0, 1e7)}


@dataclass(frozen=True)
class DoorPushback(Fault):
    """A person pushes the door back: a closing torque on the hinge that builds up to ``torque``
    N m and fades (sin^2) over ``duration`` s, once the door passes ``angle`` deg."""

    name: ClassVar[str] = "door_pushback"
    expected: ClassVar[str] = "SUCCESS (the opening resumes) or FAILURE: force limit (a safe stop)"
    angle: float = 45.0
    torque: float = 20.0
    duration: float = 1.0
    ranges: ClassVar[dict] = {"angle": (0.0, 85.0), "torque": (0.0, 200.0), "duration": (0.0, 30.0)}


@dataclass(frozen=True)
class WheelSlip(Fault):
    """The wheels slip: odometry over-reports distance by ``drift`` (a fraction) and heading by
    ``yaw_drift`` rad per m travelled."""

    name: ClassVar[str] = "wheel_slip"
    expected: ClassVar[str] = ("SUCCESS (the door is measured again from close up) or FAILURE: odometry drift "
                               "(too large to correct; the corrected stand-off unreachable)")
    drift: float = 0.05
    yaw_drift: float = 0.02
    ranges: ClassVar[dict] = {"drift": (0.0, 0.5), "yaw_drift": (0.0, 0.5)}


@dataclass(frozen=True)
class PathObstacle(Fault):
    """A box (0.5 m wide) appears ``distance`` m ahead of the base on its way, at ``at`` s."""

    name: ClassVar[str] = "path_obstacle"
    expected: ClassVar[str] = "SUCCESS (the base stops and drives around it) or FAILURE: path blocked"
    at: float = 2.0
    distance: float = 1.2
    ranges: ClassVar[dict] = {"at": (0.0, 600.0), "distance": (0.6, 3.0)}


@dataclass(frozen=True)
class StiffLever(Fault):
    """The lever's return spring has ``stiffness`` N m/rad, beyond any DoorSpec lever (0.2-5):
    at the grasp, 5 cm or so from the spindle, more than the RG2's grip holds."""

    name: ClassVar[str] = "stiff_lever"
    # A long bar on a lever of 10-16 N m/rad turns far enough under the 70 N press (4 of 30 in
    # the fault campaign, peaks 65-71 N): the door opens.
    expected: ClassVar[str] = "FAILURE: lever too stiff or SUCCESS (a long bar, pressed to the release under 70 N)"
    stiffness: float = 20.0
    ranges: ClassVar[dict] = {"stiffness": (5.0, 500.0)}


FAULTS: dict[str, type[Fault]] = {
    cls.name: cls
    for cls in (CameraBlackout, DepthDropout, FtBiasStep, FtSpikes, FtDead, GraspSlip, LockedDoor, BlockedDoor,
                DoorPushback, WheelSlip, PathObstacle, StiffLever)
}


def parse_fault(text: str) -> Fault:
    """``NAME[:key=value,...]`` -> a :class:`Fault`; one-line errors for an unknown fault, an
    unknown parameter or a bad value."""
    name, _, params = str(text).strip().partition(":")
    cls = FAULTS.get(name.strip())
    if cls is None:
        raise UnknownName("fault", name.strip(), FAULTS)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    kwargs = {}
    for item in [p for p in params.split(",") if p.strip()]:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep:
            raise InvalidSpec(f"fault {cls.name}", "parameter", item, "key=value")
        if not fields:
            raise InvalidSpec(f"fault {cls.name}", "parameter", item, "no parameters (this fault takes none)")
        if key not in fields:
            raise UnknownName(f"parameter of fault {cls.name}", key, fields)
        try:
            kwargs[key] = float(value)
        except ValueError:
            raise InvalidSpec(f"fault {cls.name}", key, value, "a number") from None
    return cls(**kwargs)
