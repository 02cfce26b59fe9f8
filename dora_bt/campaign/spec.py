"""Campaign specs: a TOML file (read with :mod:`tomllib`) that names a tree, a scene, the number
of episodes, a campaign seed, and a distribution for everything an episode randomizes.

A value is a distribution:

- a plain TOML value: fixed (``closer = 0.0``, ``hinge = "left"``, ``leaf = [0.5, 0.3, 0.2]``);
- ``{uniform = [lo, hi]}``: uniform on ``[lo, hi)`` (for colours, ``lo`` and ``hi`` are lists and
  each channel is drawn on its own);
- ``{choice = [a, b, ...]}``, optionally with ``weights = [...]``.

Sections: ``[door]`` (any :class:`dora_bt.world.DoorSpec` field, read from the class), ``[look]``
(:class:`dora_bt.world.DoorLook` parts), ``[start]`` (``distance``, ``lateral``, ``heading``: m,
m, rad, as ``dora-bt run --start``), ``[noise]`` (:class:`dora_bt.world.SensorNoise` fields),
``[recordings]`` and ``[faults]`` (see ``campaigns/faults.toml``).

Every episode is drawn from streams seeded by ``(campaign seed, episode index, name of the
field)``, so changing one field's distribution leaves every other field's draws as they were.
An episode *is* its ``dora-bt run`` command line (:attr:`Episode.argv`): the worker executes
exactly that argument vector through the CLI's own parser, so the printed rerun command
reproduces the stored row by construction.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import shlex
import tomllib
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import DoraError

TOP_KEYS = ("tree", "scene", "episodes", "seed", "time_limit", "episode_timeout", "nodes", "force_limit",
            "recordings", "door", "look", "start", "noise", "faults")
START_FIELDS = ("distance", "lateral", "heading")
FAULT_MODES = ("one", "independent", "cycle")
DEFAULT_EPISODE_TIMEOUT = 300.0  # s of wall-clock time per episode before its worker is killed (hung)
MAX_START_REDRAWS = 50  # a start inside an obstacle is drawn again, at most this often
RUN_FLAGS = ("--no-record", "--json")  # how a campaign runs an episode (a recording rerun: --record PATH)


class SpecError(DoraError):
    """A campaign spec that cannot run: where in the file, and what is wrong."""

    def __init__(self, path: object, where: str, problem: str):
        self.path, self.where, self.problem = path, where, problem
        super().__init__(f"{path}: {where}: {problem}" if where else f"{path}: {problem}")


# -- distributions ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Fixed:
    value: object

    randomized = False

    def draw(self, rng: np.random.Generator):
        return self.value

    def describe(self) -> str:
        return json.dumps(self.value)


@dataclass(frozen=True)
class Uniform:
    """Uniform on ``[low, high)``; ``low``/``high`` are numbers or equal-length tuples (per element)."""

    low: float | tuple
    high: float | tuple

    @property
    def randomized(self) -> bool:
        return self.low != self.high

    def draw(self, rng: np.random.Generator):
        if isinstance(self.low, tuple):
            return tuple(float(v) for v in rng.uniform(self.low, self.high))
        return float(rng.uniform(self.low, self.high))

    def describe(self) -> str:
        return f"uniform [{_short(self.low)}, {_short(self.high)}]"


@dataclass(frozen=True)
class Choice:
    values: tuple
    weights: tuple | None = None

    @property
    def randomized(self) -> bool:
        return len(self.values) > 1

    def draw(self, rng: np.random.Generator):
        if self.weights is None:
            k = int(rng.integers(len(self.values)))
        else:
            p = np.asarray(self.weights, dtype=float)
            k = int(rng.choice(len(self.values), p=p / p.sum()))
        return self.values[k]

    def describe(self) -> str:
        text = "choice " + ", ".join(_short(v) for v in self.values)
        return text + (f" (weights {', '.join(_short(w) for w in self.weights)})" if self.weights else "")


def _short(value) -> str:
    if isinstance(value, tuple):
        return "(" + ", ".join(_short(v) for v in value) + ")"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def parse_distribution(path, where: str, raw):
    """A TOML value -> Fixed, Uniform or Choice (a :class:`SpecError` for anything else)."""
    if not isinstance(raw, dict):
        return Fixed(_freeze(raw))
    keys = set(raw)
    if keys == {"uniform"}:
        bounds = raw["uniform"]
        if not isinstance(bounds, list) or len(bounds) != 2:
            raise SpecError(path, where, f"uniform takes [lo, hi], got {bounds!r}")
        lo, hi = bounds
        if _number(lo) and _number(hi):
            if lo > hi:
                raise SpecError(path, where, f"uniform [{lo}, {hi}]: lo > hi")
            return Uniform(float(lo), float(hi))
        if (isinstance(lo, list) and isinstance(hi, list) and len(lo) == len(hi) > 0
                and all(_number(v) for v in lo + hi)):
            if any(a > b for a, b in zip(lo, hi)):
                raise SpecError(path, where, f"uniform [{lo}, {hi}]: lo > hi in some element")
            return Uniform(tuple(float(v) for v in lo), tuple(float(v) for v in hi))
        raise SpecError(path, where, f"uniform takes two numbers (or two lists of numbers of one length), got {bounds!r}")
    if keys in ({"choice"}, {"choice", "weights"}):
        values = raw["choice"]
        if not isinstance(values, list) or not values:
            raise SpecError(path, where, f"choice takes a non-empty list, got {values!r}")
        weights = raw.get("weights")
        if weights is not None:
            if (not isinstance(weights, list) or len(weights) != len(values)
                    or not all(_number(w) and w >= 0 for w in weights) or not sum(weights) > 0):
                raise SpecError(path, where, f"weights must be {len(values)} numbers >= 0 with a positive sum, got {weights!r}")
            weights = tuple(float(w) for w in weights)
        return Choice(tuple(_freeze(v) for v in values), weights)
    raise SpecError(path, where, f"a distribution is a value, {{uniform = [lo, hi]}} or {{choice = [...], weights = [...]}}; "
                                 f"got keys {sorted(keys)}")


def _freeze(value):
    return tuple(_freeze(v) for v in value) if isinstance(value, list) else value


def cli_text(value) -> str:
    """A drawn value as ``dora-bt run`` takes it (floats as ``repr``: they parse back exactly)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return ",".join(cli_text(float(v)) if _number(v) else str(v) for v in value)
    return str(value)


# -- the spec -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class FaultDist:
    """One fault of a campaign: its probability and its parameters' distributions."""

    probability: float
    params: dict


@dataclass(frozen=True)
class CampaignSpec:
    """A loaded, validated campaign spec (paths resolved against the spec's folder)."""

    path: str
    tree: str | None  # absolute; None: dora-bt run's default tree
    scene: str
    episodes: int
    seed: int
    time_limit: float | None  # s of simulated time (--time-limit); None: dora-bt run's default
    episode_timeout: float  # s of wall-clock time before a worker is killed and the episode is 'hung'
    nodes: tuple
    force_limit: float  # N, the tree's limit: the report counts peaks above 1.1 x this
    record_failed: bool
    record_successes: int  # keep the recordings of the first K successes
    door: dict
    look: dict
    start: dict
    noise: dict
    fault_mode: str
    faults: dict  # name -> FaultDist
    digest: str  # what --resume compares: the spec's content (episodes aside), the tree's, the nodes'

    def randomized(self) -> dict[str, object]:
        """``section.field`` -> distribution, for every value that varies between episodes."""
        out = {}
        for section in ("door", "look", "start", "noise"):
            for name, dist in getattr(self, section).items():
                if dist.randomized:
                    out[f"{section}.{name}"] = dist
        for fault, fd in self.faults.items():
            for name, dist in fd.params.items():
                if dist.randomized:
                    out[f"faults.{fault}.{name}"] = dist
        return out


def _stream(seed: int, index: int, name: str) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([seed, index, zlib.crc32(name.encode())]))


def episode_seed(campaign_seed: int, index: int) -> int:
    """The seed ``dora-bt run --seed`` gets for episode ``index`` (the room, the sensors' noise)."""
    return int(np.random.SeedSequence([campaign_seed, index]).generate_state(1)[0])


@dataclass(frozen=True)
class Episode:
    """One drawn episode: its index, seed, the values drawn and the command line that runs it."""

    index: int
    seed: int
    params: dict  # {"door": {...}, "look": {...}, "start": {...}, "noise": {...}, "faults": [text, ...]}
    argv: tuple  # dora-bt's argv: ("run", ..., "--no-record", "--json")
    start_redraws: int = 0

    @property
    def faults(self) -> tuple:
        return tuple(self.params["faults"])

    def command(self) -> str:
        return "dora-bt " + shlex.join(self.argv)


def draw_episode(spec: CampaignSpec, index: int, start_redraws: int = 0) -> Episode:
    """Episode ``index`` of ``spec``; ``start_redraws``: how many starts were refused before
    (each redraw takes the next start from the same stream)."""
    from ..runner import Start

    seed = episode_seed(spec.seed, index)
    params: dict = {}
    for section in ("door", "look", "noise"):
        params[section] = {name: _jsonable(dist.draw(_stream(spec.seed, index, f"{section}.{name}")))
                           for name, dist in getattr(spec, section).items()}
    rng = _stream(spec.seed, index, "start")
    for _ in range(start_redraws + 1):
        start = {name: _jsonable(spec.start[name].draw(rng)) if name in spec.start else getattr(Start(), name)
                 for name in START_FIELDS}
    params["start"] = start
    params["faults"] = [_fault_text(name, {p: d.draw(_stream(spec.seed, index, f"faults.{name}.{p}"))
                                           for p, d in spec.faults[name].params.items()})
                        for name in _draw_faults(spec, index)]
    argv = ["run"] + ([spec.tree] if spec.tree is not None else [])
    argv += ["--scene", spec.scene, "--seed", str(seed)]
    argv.append("--start=" + ",".join(cli_text(float(start[k])) for k in START_FIELDS))
    for flag, section in (("--door", "door"), ("--look", "look"), ("--noise", "noise")):
        for name, value in params[section].items():
            argv += [flag, f"{name}={cli_text(value)}"]
    for text in params["faults"]:
        argv += ["--fault", text]
    if spec.time_limit is not None:
        argv += ["--time-limit", cli_text(float(spec.time_limit))]
    for module in spec.nodes:
        argv += ["--nodes", module]
    return Episode(index, seed, params, tuple(argv) + RUN_FLAGS, start_redraws)


def _draw_faults(spec: CampaignSpec, index: int) -> list[str]:
    rng = _stream(spec.seed, index, "faults")
    names = list(spec.faults)
    if spec.fault_mode == "cycle":
        return [names[index % len(names)]] if names else []
    if spec.fault_mode == "independent":
        return [name for name in names if rng.uniform() < spec.faults[name].probability]
    total = sum(spec.faults[name].probability for name in names)
    scale = total if total > 1.0 - 1e-6 else 1.0  # probabilities written as 1/12 = 0.0833333 add up to 1
    u, acc = rng.uniform(), 0.0
    for name in names:
        acc += spec.faults[name].probability / scale
        if u < acc:
            return [name]
    return []


def _fault_text(name: str, params: dict) -> str:
    """``--fault`` text with every parameter as ``repr`` (Fault.describe rounds to %g)."""
    values = ",".join(f"{k}={cli_text(float(v))}" for k, v in params.items())
    return f"{name}:{values}" if values else name


def _jsonable(value):
    return list(value) if isinstance(value, tuple) else value


# -- loading ------------------------------------------------------------------------------------


def load_spec(path: str | Path, episodes: int | None = None, seed: int | None = None) -> CampaignSpec:
    """Read and check ``path``; ``episodes``/``seed`` override the spec's (``--episodes``, ``--seed``).
    Every key, field and distribution is checked here; :func:`draw_all` checks every episode."""
    from ..world import SCENES, DoorLook, DoorSpec, SensorNoise
    from ..world.faults import FAULTS

    path = Path(path)
    if not path.is_file():
        raise DoraError(f"campaign spec {path} not found")
    text = path.read_text()
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(path, "", f"malformed TOML: {exc}") from None
    _known(path, "the top level", raw, TOP_KEYS)
    base = path.resolve().parent

    def get(key, kinds, default, check, expected):
        if key not in raw:
            return default
        value = raw[key]
        kinds = kinds if isinstance(kinds, tuple) else (kinds,)
        if isinstance(value, bool) and bool not in kinds or not isinstance(value, kinds) or not check(value):
            raise SpecError(path, key, f"{value!r} is not {expected}")
        return value

    tree = get("tree", str, None, bool, "a path to a tree file")
    tree_path = None
    if tree is not None:
        tree_path = (base / tree).resolve()
        if not tree_path.is_file():
            raise SpecError(path, "tree", f"tree file {tree_path} not found")
    from ..tree import DEFAULT_TREE

    if tree_path is not None and tree_path == DEFAULT_TREE.resolve():
        tree_path = None  # dora-bt run's default: the rerun commands stay short
    scene = get("scene", str, "random", lambda s: s in SCENES, f"one of {', '.join(SCENES)}")
    n = get("episodes", int, 100, lambda v: v >= 1, "an integer >= 1")
    if episodes is not None:
        n = episodes
    s = get("seed", int, 0, lambda v: v >= 0, "an integer >= 0")
    if seed is not None:
        s = seed
    time_limit = get("time_limit", (int, float), None, lambda v: v > 0, "a number of simulated seconds > 0")
    timeout = get("episode_timeout", (int, float), DEFAULT_EPISODE_TIMEOUT, lambda v: v > 0, "a number of seconds > 0")
    force_limit = get("force_limit", (int, float), 80.0, lambda v: v > 0, "a force in N > 0")
    nodes = get("nodes", list, [], lambda v: all(isinstance(m, str) for m in v), "a list of node modules")
    nodes = tuple(str((base / m).resolve()) if m.endswith(".py") or "/" in m else m for m in nodes)

    rec = _table(path, raw, "recordings")
    _known(path, "[recordings]", rec, ("failed", "successes"))
    record_failed = rec.get("failed", True)
    if not isinstance(record_failed, bool):
        raise SpecError(path, "recordings.failed", f"{record_failed!r} is not true or false")
    record_successes = rec.get("successes", 3)
    if not isinstance(record_successes, int) or isinstance(record_successes, bool) or record_successes < 0:
        raise SpecError(path, "recordings.successes", f"{record_successes!r} is not an integer >= 0")

    sections = {}
    for section, fields in (("door", DoorSpec.field_names()),
                            ("look", tuple(f.name for f in dataclasses.fields(DoorLook))),
                            ("start", START_FIELDS),
                            ("noise", tuple(f.name for f in dataclasses.fields(SensorNoise)))):
        table = _table(path, raw, section)
        _known(path, f"[{section}]", table, fields)
        sections[section] = {name: parse_distribution(path, f"{section}.{name}", table[name])
                             for name in fields if name in table}

    faults_raw = _table(path, raw, "faults")
    mode = faults_raw.get("mode", "one")
    if mode not in FAULT_MODES:
        raise SpecError(path, "faults.mode", f"{mode!r} is not one of {', '.join(FAULT_MODES)}")
    faults = {}
    for name, table in faults_raw.items():
        if name == "mode":
            continue
        if name not in FAULTS:
            raise SpecError(path, "[faults]", f"unknown fault {name!r}; known: {', '.join(sorted(FAULTS))} (and mode)")
        if not isinstance(table, dict):
            raise SpecError(path, f"faults.{name}", "is not a table ([faults.NAME] with probability = p)")
        params = tuple(f.name for f in dataclasses.fields(FAULTS[name]))
        _known(path, f"[faults.{name}]", table, ("probability",) + params)
        p = table.get("probability")
        if mode == "cycle":
            if p is not None:
                raise SpecError(path, f"faults.{name}.probability", "with mode = \"cycle\" episode i gets fault i mod n: "
                                                                  "leave the probabilities out")
            p = 1.0 / max(1, len(faults_raw) - 1)
        elif not _number(p) or not 0.0 <= p <= 1.0:
            raise SpecError(path, f"faults.{name}.probability", f"{p!r} is not a probability in [0, 1]")
        faults[name] = FaultDist(float(p), {k: parse_distribution(path, f"faults.{name}.{k}", table[k])
                                            for k in params if k in table})
    if mode == "one" and sum(f.probability for f in faults.values()) > 1.0 + 1e-9:
        raise SpecError(path, "[faults]", "with mode = \"one\" the probabilities must add up to at most 1, they add up to "
                                          f"{sum(f.probability for f in faults.values()):g}")

    digest = hashlib.sha256()
    canonical = {k: v for k, v in raw.items() if k != "episodes"}
    canonical["seed"] = s
    digest.update(json.dumps(canonical, sort_keys=True, default=str).encode())
    for file in ([tree_path] if tree_path is not None else []) + [Path(m) for m in nodes if Path(m).is_file()]:
        digest.update(Path(file).read_bytes())
    return CampaignSpec(path=str(path), tree=str(tree_path) if tree_path is not None else None, scene=scene, episodes=n,
                        seed=s, time_limit=float(time_limit) if time_limit is not None else None,
                        episode_timeout=float(timeout), nodes=nodes, force_limit=float(force_limit),
                        record_failed=record_failed, record_successes=record_successes, door=sections["door"],
                        look=sections["look"], start=sections["start"], noise=sections["noise"], fault_mode=mode,
                        faults=faults, digest=digest.hexdigest())


def _table(path, raw: dict, key: str) -> dict:
    value = raw.get(key, {})
    if not isinstance(value, dict):
        raise SpecError(path, key, f"is not a table ([{key}])")
    return value


def _known(path, where: str, table: dict, known) -> None:
    for key in table:
        if key not in known:
            raise SpecError(path, where, f"unknown key {key!r}; known: {', '.join(known)}")


# -- checking every episode before the first runs -----------------------------------------------


def parse_run_argv(argv, parser=None):
    """``dora-bt run``'s parsed arguments and the world they describe, exactly as ``dora-bt run``
    builds them: ``(args, door, start, look, noise, faults)``. Raises DoraError for bad values."""
    from .. import cli
    from ..runner import Start

    parser = parser or cli.build_parser()
    try:
        args = parser.parse_args(list(argv))
    except SystemExit:  # argparse already printed its one line
        raise DoraError(f"dora-bt {shlex.join(argv)}: not a valid command line") from None
    door = cli._door_spec(args)
    look, noise, faults = cli._world_options(args)
    return args, door, Start.parse(args.start), look, noise, faults


def check_episode(spec: CampaignSpec, episode: Episode, parser=None) -> None:
    """Build everything ``dora-bt run`` would build from the episode's argv (the door, the start,
    the look, the noise, the faults); a bad value becomes one line naming the episode."""
    try:
        parse_run_argv(episode.argv, parser)
    except DoraError as exc:
        raise DoraError(f"{spec.path}: episode {episode.index} (seed {episode.seed}): {exc}") from None


def check_spec(spec: CampaignSpec) -> None:
    """What the spec names exists and loads: the tree (``dora-bt check``'s errors) and the node
    modules."""
    from ..bt import load_node_modules
    from ..tree import DEFAULT_TREE, check_tree
    nodes, origins = load_node_modules(list(spec.nodes))
    tree = spec.tree or str(DEFAULT_TREE)
    errors = [p for p in check_tree(tree, nodes, origins) if p.severity == "error"]
    if errors:
        raise SpecError(spec.path, "tree", f"{errors[0]} ({len(errors)} error(s): dora-bt check {tree})")


def draw_all(spec: CampaignSpec) -> list[Episode]:
    """Every episode of the campaign, each checked as ``dora-bt run`` would check it."""
    from .. import cli

    check_spec(spec)
    parser = cli.build_parser()
    episodes = []
    for index in range(spec.episodes):
        episode = draw_episode(spec, index)
        check_episode(spec, episode, parser)
        episodes.append(episode)
    from ..world.sim import IMPLEMENTED_FAULTS

    missing = sorted({name for e in episodes for name in (t.partition(":")[0] for t in e.faults)} - set(IMPLEMENTED_FAULTS))
    if missing:
        raise SpecError(spec.path, "[faults]", f"the world does not simulate {', '.join(missing)} yet "
                                               "(dora_bt.world.sim.IMPLEMENTED_FAULTS)")
    return episodes
