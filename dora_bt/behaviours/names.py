"""The XML IDs of dora-bt's behaviours (a list the loader reads without importing them)."""

NODES = (
    "DetectDoor",
    "RemeasureIfAtEdge",
    "Navigate",
    "NavigateToHandle",
    "TurnInPlace",
    "BackUp",
    "DetectHandle",
    "Grasp",
    "Unlatch",
    "AdaptiveOpen",
    "Release",
    "FaultIs",
)
