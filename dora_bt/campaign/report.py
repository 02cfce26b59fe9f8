"""What a campaign says: the summary (``--json``'s object) and ``report.html`` with its PNG plots
(drawn with OpenCV) in ``<out>/plots/``.

"Success" is the tree's status SUCCESS; the door's final and largest angles stand beside it
(a closer may swing a door back after the release). Rates carry 95 % Wilson score intervals.
Failure reasons are grouped with their numbers taken out, so that equal causes count as one.
Every file is written under a temporary name and renamed, so a report is whole or absent.
"""

from __future__ import annotations

import json

import html
import math
import os
import re
import time
from collections import Counter, defaultdict
from pathlib import Path

import cv2
import numpy as np

SUCCESS = "SUCCESS"
Z95 = 1.959963984540054
_NUMBER = re.compile(r"(?<![A-Za-z_])[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def wilson(k: int, n: int, z: float = Z95) -> tuple[float | None, float | None]:
    """The Wilson score interval of ``k`` successes in ``n`` trials."""
    if n == 0:
        return None, None
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def normalise_reason(reason: str | None) -> str:
    """A reason with its numbers replaced by ``#`` ("|F|=118.3 N > limit 80 N" -> "|F|=# N > limit # N")."""
    return _NUMBER.sub("#", reason or "(no reason)").strip()


def fault_names(row: dict) -> list[str]:
    return [text.partition(":")[0] for text in row["faults"]]


def fault_params(text: str) -> dict[str, float]:
    _, _, params = text.partition(":")
    return {k: float(v) for k, _, v in (p.partition("=") for p in params.split(",") if p)}


def as_expected(expected: str, row: dict) -> bool:
    """Whether an episode ended as its fault's ``expected`` text says: "SUCCESS (...)" (with the
    target opened by the truth), "FAILURE:
    what the robot perceived", or alternatives joined by " or " (a FAILURE counts when its reason
    contains the words after "FAILURE:", parentheses left out)."""
    for option in expected.split(" or "):
        option = re.sub(r"\(.*?\)", "", option).strip()
        if option.startswith(SUCCESS) and row["status"] == SUCCESS and opened(row) is not False:
            return True  # a SUCCESS whose target did not open by the truth is no recovery
        if option.startswith("FAILURE") and row["status"] == "FAILURE":
            words = option.partition(":")[2].strip().lower()
            if words and words in (row["reason"] or "").lower():
                return True
    return False


FRONT_KINDS = ("cabinet_door", "drawer", "lid")  # targets other than a door (the outcome's target_kind)


def door_kind(row: dict) -> str:
    """``opens-hinge`` for a door whose spec the campaign drew, the outcome's ``target_kind``
    for a kitchen front or the lid, else "from the scene"."""
    kind = _outcome(row).get("target_kind")
    if kind not in (None, "door"):
        return kind
    door = row["params"].get("door", {})
    if "opens" in door and "hinge" in door:
        return f"{door['opens']}-{door['hinge']}"
    return "door" if kind == "door" else "from the scene"


def door_closing(row: dict) -> str | None:
    """Whether the drawn door's leaf, let go 90 deg open, closes by itself: its closer's
    torque there (``closer`` x pi/2) against its hinge's friction, from the drawn spec (the
    simulator's parameters: scoring only), after ``pull: `` or ``push: `` where the spec
    drew that. None where the campaign drew no closer and friction, or the target is not a
    door."""
    door = row["params"].get("door", {})
    if door_kind(row) in FRONT_KINDS or not isinstance(door.get("closer"), (int, float)) \
            or not isinstance(door.get("friction"), (int, float)):
        return None
    opens = f"{door['opens']}: " if door.get("opens") else ""
    if door["closer"] <= 0.0:
        return f"{opens}no closer"
    if door["closer"] * math.pi / 2 > door["friction"]:
        return f"{opens}closes by itself (closer beats friction)"
    return f"{opens}stays open (friction holds it against the closer)"


def _outcome(row: dict) -> dict:
    """The row's whole outcome as a dict (stored as JSON text; {} where there is none)."""
    outcome = row.get("outcome")
    if isinstance(outcome, str):
        try:
            outcome = json.loads(outcome)
        except ValueError:
            outcome = None
    return outcome if isinstance(outcome, dict) else {}


def opened(row: dict) -> bool | None:
    """Whether the episode's target opened by the simulator's truth: the outcome's ``opened``
    (the kitchen's fronts) where it has one, else ``door_opened``."""
    outcome = _outcome(row)
    if outcome.get("opened") is not None:
        return bool(outcome["opened"])
    return None if row.get("door_opened") is None else bool(row["door_opened"])


def summarize(rows: list[dict], spec, sessions: list[dict], backend: str, workers: int, results: Path,
              report: Path) -> dict:
    """``dora-bt campaign --json``'s object."""
    finished = len(rows)
    succeeded = sum(r["status"] == SUCCESS for r in rows)
    low, high = wilson(succeeded, finished)
    by_fault: dict[str, dict] = {}
    for r in rows:
        for name in fault_names(r) or ["none"]:
            entry = by_fault.setdefault(name, {"episodes": 0, "succeeded": 0})
            entry["episodes"] += 1
            entry["succeeded"] += r["status"] == SUCCESS
    elapsed = sum(max(0.0, s["updated"] - s["started"]) for s in sessions if s["episodes"])
    slots = sum(s["workers"] * max(0.0, s["updated"] - s["started"]) for s in sessions if s["episodes"])
    ran = sum(s["episodes"] for s in sessions)
    busy = sum(s["busy_s"] for s in sessions)
    peaks = [r["peak_force_n"] for r in rows if r["peak_force_n"] is not None]
    excess = [r["idx"] for r in rows if r["peak_force_n"] is not None and r["peak_force_n"] > 1.1 * spec.force_limit]
    sim = sum(r["sim_time_s"] or 0.0 for r in rows)
    wall = sum(r["wall_time_s"] or 0.0 for r in rows)
    return {
        "episodes": spec.episodes,
        "finished": finished,
        "succeeded": succeeded,
        "success_rate": succeeded / finished if finished else None,
        "wilson_low": low,
        "wilson_high": high,
        "crashed": sum(r["status"] == "crashed" for r in rows),
        "hung": sum(r["status"] == "hung" for r in rows),
        "episodes_per_hour": ran / elapsed * 3600.0 if elapsed > 0 else None,
        "workers": workers,
        "backend": backend,
        "by_fault": dict(sorted(by_fault.items())),
        "results": str(results),
        "report": str(report),
        "utilisation": busy / slots if slots > 0 else None,  # sum of episode wall times / (workers x elapsed)
        "elapsed_s": elapsed,
        "realtime_factor": sim / wall if wall > 0 else None,  # simulated s per s of the missions' tick loops
        "peak_force_max_n": max(peaks) if peaks else None,
        "force_excesses": len(excess),  # episodes whose peak force passed 1.1 x force_limit
        # SUCCESS episodes whose door did not open to 90 deg by the simulator's truth (the tree
        # believed it open): for a door-opening tree, failures its status does not show.
        "succeeded_not_opened": sum(r["status"] == SUCCESS and opened(r) is False for r in rows),
        "succeeded_and_opened": sum(r["status"] == SUCCESS and opened(r) is True for r in rows),
        "start_redraws": sum(r["start_redraws"] or 0 for r in rows),
    }


# -- plots ------------------------------------------------------------------------------------

FONT = cv2.FONT_HERSHEY_SIMPLEX
INK, GRID, BAR, BAD, WHISKER = (40, 40, 40), (225, 225, 225), (180, 130, 60), (70, 70, 200), (30, 30, 30)  # BGR


def _text(img, text, org, scale=0.42, color=INK, thickness=1, anchor="left"):
    (w, h), _ = cv2.getTextSize(text, FONT, scale, thickness)
    x, y = org
    if anchor == "center":
        x -= w // 2
    elif anchor == "right":
        x -= w
    cv2.putText(img, text, (int(x), int(y)), FONT, scale, color, thickness, cv2.LINE_AA)
    return w, h


def rate_chart(title: str, groups: list[tuple[str, int, int]], xlabel: str = "") -> np.ndarray:
    """Success rate per group (label, successes, episodes) as bars with Wilson whiskers; the
    episode count above each bar. Where every interval lies above 50 %, the axis starts at the
    10 % step below the lowest (the title says so): at 97 % the bins' differences show."""
    n_groups = max(len(groups), 1)
    left, right, top, bottom = 60, 20, 44, 64
    area = 510  # px of bars: two charts side by side on the page
    bar_w = int(min(90, max(28, area / n_groups)))
    widest = max([cv2.getTextSize(label[:16], FONT, 0.34, 1)[0][0] for label, _, _ in groups] or [0])
    if widest > bar_w - 4:  # labels are staggered on two lines: each needs two bars' room
        bar_w = max(bar_w, widest // 2 + 12)
    area = max(area, bar_w * n_groups)
    width = left + right + area
    x_start = left + (area - bar_w * n_groups) // 2
    height = 330
    img = np.full((height, width, 3), 255, np.uint8)
    plot_h = height - top - bottom
    lows = [wilson(k, n)[0] for _, k, n in groups if n]
    floor = math.floor(min(lows) * 10) / 10 if lows else 0.0
    floor = floor if floor >= 0.5 else 0.0
    step = 25 if floor == 0.0 else 10 if floor <= 0.7 else 5

    def to_y(v: float) -> int:
        return top + plot_h - int(round(plot_h * (max(v, floor) - floor) / (1.0 - floor)))

    _text(img, title + (f" (axis from {100 * floor:.0f}%)" if floor else ""), (left, 24), 0.55, thickness=1)
    for pct in range(int(round(100 * floor)), 101, step):
        y = to_y(pct / 100)
        cv2.line(img, (left, y), (width - right, y), GRID, 1)
        _text(img, f"{pct}%", (left - 6, y + 4), 0.38, anchor="right")
    for i, (label, k, n) in enumerate(groups):
        x0 = x_start + i * bar_w + 4
        x1 = x_start + (i + 1) * bar_w - 4
        cx = (x0 + x1) // 2
        if n:
            rate = k / n
            y = to_y(rate)
            cv2.rectangle(img, (x0, y), (x1, top + plot_h), BAR if rate >= 0.5 else BAD, -1)
            lo, hi = wilson(k, n)
            ylo, yhi = (to_y(v) for v in (lo, hi))
            cv2.line(img, (cx, ylo), (cx, yhi), WHISKER, 1, cv2.LINE_AA)
            cv2.line(img, (cx - 5, ylo), (cx + 5, ylo), WHISKER, 1)
            cv2.line(img, (cx - 5, yhi), (cx + 5, yhi), WHISKER, 1)
            _text(img, f"n={n}", (cx, max(yhi - 5, top - 4)), 0.33, anchor="center")
        else:
            _text(img, "n=0", (cx, top + plot_h - 5), 0.33, color=(160, 160, 160), anchor="center")
        text = label[:16]
        crowded = cv2.getTextSize(text, FONT, 0.34, 1)[0][0] > bar_w - 4  # stagger labels wider than their bar
        _text(img, text, (cx, top + plot_h + 16 + (14 if crowded and i % 2 else 0)), 0.34, anchor="center")
    cv2.line(img, (left, top + plot_h), (width - right, top + plot_h), INK, 1)
    if xlabel:
        _text(img, xlabel, (left + (width - left - right) // 2, height - 8), 0.42, anchor="center")
    return img


def count_chart(title: str, items: list[tuple[str, int]]) -> np.ndarray:
    """Horizontal bars: a count per label (failure reasons)."""
    items = items[:20] or [("(none)", 0)]
    row_h, top, label_w, width = 22, 40, 840, 1200
    height = top + row_h * len(items) + 16
    img = np.full((height, width, 3), 255, np.uint8)
    _text(img, title, (12, 24), 0.55)
    most = max(c for _, c in items) or 1
    for i, (label, count) in enumerate(items):
        y = top + i * row_h
        text = label if len(label) <= 125 else label[:122] + "..."
        _text(img, text, (label_w - 8, y + 15), 0.36, anchor="right")
        x1 = label_w + int((width - label_w - 60) * count / most)
        cv2.rectangle(img, (label_w, y + 3), (max(x1, label_w + 1), y + row_h - 3), BAD, -1)
        _text(img, str(count), (x1 + 6, y + 15), 0.4)
    return img


def _write_png(path: Path, img: np.ndarray) -> None:
    tmp = path.with_name(f".{path.stem}.tmp.png")
    if not cv2.imwrite(str(tmp), img):
        raise OSError(f"could not write {tmp}")
    os.replace(tmp, path)


def _param_value(row: dict, key: str):
    section, _, name = key.partition(".")
    if section == "faults":
        fault, _, param = name.partition(".")
        for text in row["faults"]:
            if text.partition(":")[0] == fault:
                return fault_params(text).get(param)
        return None
    value = row["params"].get(section, {}).get(name)
    if isinstance(value, list):  # a colour: its mean
        return float(np.mean(value))
    return value


def parameter_groups(rows: list[dict], key: str, dist, bins: int = 8) -> list[tuple[str, int, int]]:
    """(label, successes, episodes) per bin of a numeric parameter, or per value of a choice."""
    pairs = [(_param_value(r, key), r["status"] == SUCCESS) for r in rows]
    pairs = [(v, ok) for v, ok in pairs if v is not None]
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v, _ in pairs)
    values = getattr(dist, "values", None)
    if values is not None and not isinstance(values[0], (list, tuple)) and (not numeric or len(values) <= 12):
        return [(str(v), sum(ok for x, ok in pairs if x == v), sum(x == v for x, _ in pairs)) for v in values]
    if not pairs or not numeric:
        return []
    lo, hi = (float(np.mean(dist.low)), float(np.mean(dist.high))) if hasattr(dist, "low") else (
        min(v for v, _ in pairs), max(v for v, _ in pairs))
    if hi <= lo:
        hi = lo + 1e-9
    edges = np.linspace(lo, hi, bins + 1)
    groups = []
    for i in range(bins):
        inside = [ok for v, ok in pairs if edges[i] <= v < edges[i + 1] or (i == bins - 1 and v == edges[-1])]
        groups.append((f"{(edges[i] + edges[i + 1]) / 2:.3g}", sum(inside), len(inside)))
    return groups


# -- the page ---------------------------------------------------------------------------------

CSS = """
body{font:14px/1.45 system-ui,sans-serif;margin:24px auto;max-width:1240px;color:#222;padding:0 16px}
h1{font-size:22px;margin-bottom:4px}h2{font-size:17px;margin-top:30px;border-bottom:1px solid #ddd}
table{border-collapse:collapse;margin:8px 0}td,th{border:1px solid #ddd;padding:3px 8px;text-align:left;vertical-align:top}
th{background:#f4f4f4}td.n{text-align:right;font-variant-numeric:tabular-nums}code{font-size:12px;word-break:break-all}
.muted{color:#777}.plots{display:flex;flex-wrap:wrap;gap:10px}.plots figure{margin:0}.plots img{border:1px solid #eee;display:block}pre{font-size:12px;background:#f8f8f8;padding:8px;overflow:auto;max-height:360px}
.big{font-size:28px;font-weight:600}tr.command td{border-top:none;padding-top:0;color:#555}
"""


def _e(value) -> str:
    return html.escape("" if value is None else str(value))


def _f(value, digits: int = 1) -> str:
    if value is None:
        return ""
    text = f"{value:.{digits}f}"
    return text[1:] if text.startswith("-") and float(text) == 0.0 else text  # no "-0.0"


def _pct(rate) -> str:
    return "" if rate is None else f"{100.0 * rate:.1f}%"


def _rate_cells(k: int, n: int) -> str:
    lo, hi = wilson(k, n)
    return (f'<td class="n episodes">{n}</td><td class="n succeeded">{k}</td><td class="n rate">{_pct(k / n if n else None)}</td>'
            f'<td class="n">{_pct(lo)} - {_pct(hi)}</td>')


def write_report(out: Path, rows: list[dict], spec, summary: dict, sessions: list[dict]) -> Path:
    """``out/report.html`` and its plots in ``out/plots/``; returns the page's path."""
    from ..world.faults import FAULTS

    out = Path(out)
    plots = out / "plots"
    plots.mkdir(parents=True, exist_ok=True)
    images: dict[str, list[tuple[str, str]]] = defaultdict(list)  # section -> [(file name, caption)]

    def plot(section: str, name: str, img: np.ndarray, caption: str) -> None:
        _write_png(plots / name, img)
        images[section].append((name, caption))

    def figures(section: str) -> str:
        return ('<div class="plots">' + "".join(
            f'<figure><img src="plots/{_e(name)}" alt="{_e(caption)}"><figcaption class="muted">{_e(caption)}</figcaption>'
            "</figure>" for name, caption in images[section]) + "</div>")

    kinds = defaultdict(lambda: [0, 0])
    for r in rows:
        kinds[door_kind(r)][0] += r["status"] == SUCCESS
        kinds[door_kind(r)][1] += 1
    plot("kind", "by-door-kind.png", rate_chart("success by kind (a door's opens-hinge, or the target's)", [(k, v[0], v[1]) for k, v in sorted(kinds.items())]),
         "success by door kind")
    faults = defaultdict(lambda: [0, 0])
    for r in rows:
        for name in fault_names(r) or ["none"]:
            faults[name][0] += r["status"] == SUCCESS
            faults[name][1] += 1
    if len(faults) > 1 or "none" not in faults:
        plot("fault", "by-fault.png", rate_chart("success by fault", [(k, v[0], v[1]) for k, v in sorted(faults.items())]),
             "success by fault")
    failed = [r for r in rows if r["status"] != SUCCESS]
    reasons = Counter(f"{r['status']}: {normalise_reason(r['reason'])}" for r in failed)
    plot("reasons", "failure-reasons.png", count_chart(f"failure reasons ({len(failed)} episodes not SUCCESS)", reasons.most_common()),
         "failure reasons")
    for key, dist in spec.randomized().items():
        groups = parameter_groups(rows, key, dist)
        if groups:
            plot("params", f"param-{key.replace('.', '-')}.png", rate_chart(f"success against {key}", groups, key),
                 f"success against {key} ({dist.describe()})")

    s = summary
    tree_name = spec.tree or ("per target kind (dora-bt run's default for the scene)" if spec.scene == "mixed"
                              else "trees/open_door.xml (default)")
    body = [f"<h1>Campaign {_e(Path(spec.path).name)}</h1>",
            f'<p class="muted">{_e(spec.path)} &middot; tree {_e(tree_name)} &middot; '
            f"scene {_e(spec.scene)} &middot; seed {spec.seed} &middot; written {_e(time.strftime('%Y-%m-%d %H:%M:%S'))}</p>",
            f'<p class="big">{s["succeeded"]} / {s["finished"]} SUCCESS ({_pct(s["success_rate"])}; 95% Wilson '
            f'{_pct(s["wilson_low"])} - {_pct(s["wilson_high"])})</p>',
            '<table id="summary">']
    fields = [("episodes", "episodes in the campaign", s["episodes"]), ("finished", "finished", s["finished"]),
              ("succeeded", "SUCCESS", s["succeeded"]), ("success_rate", "success rate", _pct(s["success_rate"])),
              ("wilson_low", "95% Wilson interval", f"{_pct(s['wilson_low'])} - {_pct(s['wilson_high'])}"),
              ("crashed", "crashed", s["crashed"]), ("hung", "hung", s["hung"]),
              ("episodes_per_hour", "episodes per hour", _f(s["episodes_per_hour"], 0)),
              ("utilisation", "utilisation (episode wall time / (workers x elapsed))", _pct(s["utilisation"])),
              ("realtime_factor", "simulated s per wall s (tick loops)", _f(s["realtime_factor"], 1)),
              ("workers", "workers", f"{s['workers']} ({s['backend']})"),
              ("peak_force_max_n", "largest peak force (N)", _f(s["peak_force_max_n"], 1)),
              ("force_excesses", f"episodes with a peak force above {1.1 * spec.force_limit:g} N (1.1 x limit)",
               s["force_excesses"]),
              ("succeeded_not_opened", "SUCCESS, but the target not opened (the simulator's truth: a door to 90 deg)",
               s["succeeded_not_opened"]),
              ("start_redraws", "starts drawn again (inside an obstacle or outside the room)", s["start_redraws"])]
    body += [f'<tr><th>{_e(label)}</th><td class="n" id="{key}">{_e(value)}</td></tr>' for key, label, value in fields]
    body.append("</table>")
    ok = [r for r in rows if r["status"] == SUCCESS and door_kind(r) not in FRONT_KINDS]  # the door's angles: doors only
    if ok:
        swung = [r for r in ok if (r["door_angle_deg"] or 0.0) < 90.0]
        body.append(f"<p>Of the SUCCESS episodes, the door's largest angle was {_f(min(r['max_door_angle_deg'] or 0 for r in ok))}"
                    f" - {_f(max(r['max_door_angle_deg'] or 0 for r in ok))} deg; {len(swung)} ended below 90 deg "
                    f"(a closer swings the door back after the release).</p>")

    body.append("<h2>By kind</h2><table id=\"by-kind\"><tr><th>kind (a door: opens-hinge)</th><th>episodes</th><th>SUCCESS</th>"
                "<th>rate</th><th>95% Wilson</th></tr>")
    for kind, (k, n) in sorted(kinds.items()):
        body.append(f'<tr data-kind="{_e(kind)}"><td>{_e(kind)}</td>{_rate_cells(k, n)}</tr>')
    body.append("</table>")
    body.append(figures("kind"))
    closing = defaultdict(lambda: [0, 0])
    for r in rows:
        if (c := door_closing(r)) is not None:
            closing[c][0] += r["status"] == SUCCESS
            closing[c][1] += 1
    if closing:
        body.append("<h2>By closer</h2><p class=\"muted\">Whether the door's leaf, let go 90 deg open, closes by "
                    "itself: the closer's torque there (closer x pi/2) against the hinge's friction, from the drawn "
                    "spec.</p><table id=\"by-closer\"><tr><th>the leaf let go at 90 deg</th><th>episodes</th>"
                    "<th>SUCCESS</th><th>rate</th><th>95% Wilson</th></tr>")
        for c, (k, n) in sorted(closing.items()):
            body.append(f'<tr data-closing="{_e(c)}"><td>{_e(c)}</td>{_rate_cells(k, n)}</tr>')
        body.append("</table>")
    body.append("<h2>By fault</h2><p class=\"muted\"><i>as expected</i>: SUCCESS where the fault expects a recovery, "
                "or FAILURE with a reason that names what the fault's expected outcome names.</p>"
                "<table id=\"by-fault\"><tr><th>fault</th><th>expected</th><th>episodes</th>"
                "<th>SUCCESS</th><th>rate</th><th>95% Wilson</th><th>as expected</th><th>not SUCCESS, by status</th></tr>")
    for name, (k, n) in sorted(faults.items()):
        expected = FAULTS[name].expected if name in FAULTS else "SUCCESS"
        mine = [r for r in rows if name in (fault_names(r) or ["none"])]
        statuses = Counter(r["status"] for r in mine if r["status"] != SUCCESS)
        body.append(f'<tr data-fault="{_e(name)}"><td>{_e(name)}</td><td>{_e(expected)}</td>{_rate_cells(k, n)}'
                    f'<td class="n expected">{sum(as_expected(expected, r) for r in mine)}</td>'
                    f"<td>{_e(', '.join(f'{st} {c}' for st, c in sorted(statuses.items())))}</td></tr>")
    body.append("</table>")

    body.append(figures("fault"))

    body.append("<h2>Success against each randomized parameter</h2><p class=\"muted\">Binned rate with its 95 % Wilson "
                "interval; a colour counts by the mean of its r, g, b.</p>")
    body.append(figures("params"))
    body.append("<h2>Failure reasons</h2>")
    body.append(figures("reasons"))
    body.append('<table id="reasons"><tr><th>count</th><th>status: reason (numbers as #)</th>'
                "<th>episodes</th></tr>")
    for reason, count in reasons.most_common():
        idx = [r["idx"] for r in failed if f"{r['status']}: {normalise_reason(r['reason'])}" == reason]
        body.append(f'<tr><td class="n">{count}</td><td>{_e(reason)}</td><td>{_e(", ".join(map(str, idx[:20])))}'
                    f"{' ...' if len(idx) > 20 else ''}</td></tr>")
    body.append("</table>")

    body.append(f'<h2>Episodes not SUCCESS ({len(failed)})</h2><p class="muted">Each command reruns its episode alone '
                "(drop <code>--no-record</code> to record it); a kept recording opens with <code>rerun FILE</code>. "
                "<i>reproduced</i>: the recording rerun ended as the row says.</p>")
    body.append(_episode_table("failed", failed[:500]))
    slowest = sorted((r for r in rows if r["episode_s"] is not None), key=lambda r: -r["episode_s"])[:10]
    body.append("<h2>Slowest episodes</h2>")
    body.append(_episode_table("slowest", slowest))
    broken = [r for r in rows if r["status"] in ("crashed", "hung")]
    body.append(f'<h2>Crashed and hung episodes ({len(broken)})</h2><table id="broken"><tr><th>episode</th><th>status</th>'
                "<th>worker</th><th>reason, traceback</th></tr>")
    for r in broken:
        body.append(f'<tr data-episode="{r["idx"]}"><td class="n">{r["idx"]}</td><td class="status">{_e(r["status"])}</td>'
                    f"<td>{_e(r['worker'])}</td><td>{_e(r['reason'])}<details><summary>traceback / worker log</summary>"
                    f"<pre>{_e(r['traceback'])}</pre></details><code>{_e(r['command'])}</code></td></tr>")
    body.append("</table>")

    body.append('<h2>Sessions</h2><table id="sessions"><tr><th>#</th><th>backend</th><th>workers</th><th>started</th>'
                "<th>elapsed s</th><th>episodes</th><th>busy s</th><th>utilisation</th></tr>")
    for se in sessions:
        elapsed = max(0.0, se["updated"] - se["started"])
        util = se["busy_s"] / (se["workers"] * elapsed) if elapsed > 0 and se["workers"] else None
        body.append(f"<tr><td>{se['id']}</td><td>{_e(se['backend'])}</td><td class=\"n\">{se['workers']}</td>"
                    f"<td>{_e(time.strftime('%Y-%m-%d %H:%M:%S', time.localtime(se['started'])))}</td>"
                    f'<td class="n">{elapsed:.1f}</td><td class="n">{se["episodes"]}</td><td class="n">{se["busy_s"]:.1f}</td>'
                    f'<td class="n">{_pct(util)}</td></tr>')
    body.append("</table>")
    body.append("<h2>The spec</h2><table>")
    for key, dist in spec.randomized().items():
        body.append(f"<tr><th>{_e(key)}</th><td>{_e(dist.describe())}</td></tr>")
    body.append("</table>")

    page = ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>dora-bt campaign "
            f"{_e(Path(spec.path).name)}</title><style>{CSS}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n")
    path = out / "report.html"
    part = out / "report.html.part"
    part.write_text(page)
    os.replace(part, path)
    return path


def _episode_table(table_id: str, rows: list[dict]) -> str:
    out = [f'<table id="{table_id}"><tr><th>episode</th><th>seed</th><th>status</th><th>reason</th><th>door deg final / max</th>'
           "<th>peak N</th><th>episode s</th><th>faults</th><th>recording</th></tr>"]
    for r in rows:
        rec = f'<a href="{_e(r["recording"])}">{_e(r["recording"])}</a>' if r["recording"] else ""
        if r["reproduced"] is not None:
            rec += " (reproduced)" if r["reproduced"] else " (<b>NOT reproduced</b>)"
        out.append(f'<tr data-episode="{r["idx"]}"><td class="n idx">{r["idx"]}</td><td class="n">{r["seed"]}</td>'
                   f'<td class="status">{_e(r["status"])}</td><td>{_e(r["reason"])}</td>'
                   f'<td class="n">{_f(r["door_angle_deg"])} / {_f(r["max_door_angle_deg"])}</td>'
                   f'<td class="n peak">{_f(r["peak_force_n"])}</td><td class="n">{_f(r["episode_s"], 2)}</td>'
                   f"<td>{_e(', '.join(r['faults']))}</td><td>{rec}</td></tr>"
                   f'<tr class="command"><td></td><td colspan="8"><code>{_e(r["command"])}</code></td></tr>')
    out.append("</table>")
    return "\n".join(out)
