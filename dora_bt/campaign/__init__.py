"""Campaigns: many randomized missions (and faults) from one TOML spec, on local worker processes
or a Ray cluster, with every episode's row in SQLite and a report a person can read.

``dora-bt campaign campaigns/default.toml`` runs one; see ``campaigns/`` for specs to copy.
"""

from .run import Campaign as Campaign
from .run import run_cli as run_cli
from .spec import CampaignSpec as CampaignSpec
from .spec import Episode as Episode
from .spec import draw_all as draw_all
from .spec import draw_episode as draw_episode
from .spec import load_spec as load_spec
from .store import Store as Store
