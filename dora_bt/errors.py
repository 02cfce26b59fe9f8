"""The package's exceptions: one root, a few kinds, messages built in ``__init__``.

The CLI catches :class:`DoraError` and prints its message as one line.
"""

from __future__ import annotations


class DoraError(Exception):
    """Root of every error dora-bt raises on purpose."""


class InvalidSpec(DoraError):
    """A value given for a spec field is out of range or of the wrong kind."""

    def __init__(self, spec: str, field: str, value: object, expected: str):
        self.spec, self.field, self.value, self.expected = spec, field, value, expected
        super().__init__(f"{spec}.{field}={value!r} is invalid: expected {expected}")


class UnknownName(DoraError):
    """A name (scene, door field, tree node, ...) that dora-bt does not know."""

    def __init__(self, kind: str, name: str, known: "list[str] | tuple[str, ...]"):
        self.kind, self.name, self.known = kind, name, tuple(known)
        super().__init__(f"unknown {kind} {name!r}; known: {', '.join(sorted(self.known))}")


class TreeError(DoraError):
    """A behaviour tree file that cannot be loaded."""

    def __init__(self, path: object, reason: str):
        self.path, self.reason = path, reason
        super().__init__(f"cannot load tree {path}: {reason}")


class StartRefused(DoraError):
    """A start pose the robot cannot be put at: inside an obstacle, or outside the room."""

    def __init__(self, xy, why: str):
        self.xy, self.why = (float(xy[0]), float(xy[1])), why
        super().__init__(f"start ({self.xy[0]:.2f}, {self.xy[1]:.2f}) m {why}")
