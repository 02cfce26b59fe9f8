"""Users' own dora-bt nodes: ``dora-bt run trees/knock_then_open.xml --nodes my_robot_nodes``."""

from .knock import KnockBeforeOpening as KnockBeforeOpening

NODES = {"KnockBeforeOpening": KnockBeforeOpening}
