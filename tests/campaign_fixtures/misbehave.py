"""A node that misbehaves on purpose, for the campaign's worker tests. In the workshop the base
starts at x = -lateral (m), so the spec's start lateral picks what happens:

lateral  0: SUCCESS at once        lateral -1: hangs (sleeps for ever)
lateral  1: segfault               lateral -2: raises a Python exception
lateral  2: os._exit(3)
"""

import ctypes
import os
import time

import py_trees

from dora_bt.behaviours import RobotBehaviour

MODES = {0: "ok", -1: "hang", 1: "segfault", -2: "exception", 2: "exit"}  # by start lateral


def mode_for(lateral: float) -> str:
    return MODES[round(lateral)]


class Misbehave(RobotBehaviour):
    """Does what the start's lateral offset says (see the module)."""

    INPUT_PORTS = {}
    OUTPUT_PORTS = {}

    def update(self):
        mode = mode_for(-self.robot.odometry().x)
        if mode == "hang":
            while True:
                time.sleep(1.0)
        if mode == "segfault":
            ctypes.string_at(0)
        if mode == "exception":
            raise ZeroDivisionError("misbehave: a bug in a node")
        if mode == "exit":
            os._exit(3)
        return py_trees.common.Status.SUCCESS
