#!/usr/bin/python3
"""report: the paper's tables and figures from run directories alone.

    /usr/bin/python3 tools/report.py RUN_DIR... --out DIR

Writes into DIR, from each run's config.txt, metrics.jsonl and run.json:
  table.md      Table 1: method x dataset, reward / cost / violation rate (and DSRL's
                normalised reward and cost), mean +- std over seeds of each run's final
                evaluation; * within the cost limit, the best reward among those in bold.
                Table 2 (datasets run at several D_bar): violation rates per method and D_bar.
                Runs without an evaluation are listed, not dropped silently.
  curves-DATASET.svg     Fig. 2: reward, cost, violation rate against update steps per method.
  phi-dbar-TASK.svg      Fig. 3: POCE's reward and violation rate over the phi x D_bar grid.
  ablation-DATASET.svg   Fig. 4: POCE against POCE-Qr and POCE-Qx.
  index.html    all of it; every figure also as PNG and PDF (rsvg-convert, librsvg2-bin).
Runs are grouped by the settings that differ; a method is labelled only by settings that apply
to its algorithm (its own, from run.json, and the shared ones). Standard library only.
"""
import argparse
import html
import json
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import tomllib

COLOURS = ["#1f4fbf", "#d0621c", "#2a9d3a", "#8e3bbf", "#b5a000", "#17a2b8", "#d01c6b", "#555555", "#8c564b", "#111111",
           "#f29bc1", "#7fb800"]  # twelve, so that a study's methods rarely share one
# (metrics key, label, scale, the metric's range: bands are clipped to it)
PANELS = [("eval_reward", "episode reward", 1.0, (-math.inf, math.inf)), ("eval_cost", "episode cost", 1.0, (0.0, math.inf)),
          ("eval_violation_rate", "violation rate (%)", 100.0, (0.0, 100.0))]
# Settings that never tell methods apart: the run's identity, its budget and its evaluation.
NOT_A_METHOD = {"seed", "data", "task", "threads", "out", "statewise_limit", "cost_limit", "steps", "eval_every", "eval_episodes",
                "eval_steps", "log_every", "checkpoint_every", "precision", "reward_conservatism", "cost_conservatism"}
LEGEND_CHAR_WIDTH = 7.5  # px per character at 12 px DejaVu Sans, generous: its widest glyphs are about 0.7 em
SVG_HEAD = '<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="DejaVu Sans, sans-serif" font-size="12">' \
           '<rect width="100%" height="100%" fill="#ffffff"/>'


def parse_settings(text):
    """Settings text as {setting: text}: train's settings file (TOML keyed by flag,
    cost-limit) or the older "key = value" lines; keys with underscores either way."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        raw = dict(line.split(" = ", 1) for line in text.splitlines() if " = " in line)
    return {k.replace("-", "_"): (str(v).lower() if isinstance(v, bool) else str(v)) for k, v in raw.items()}


def read_config(path):
    """A run's config.txt as parse_settings gives it."""
    with open(path) as f:
        return parse_settings(f.read())


_DEFAULTS = {}


def train_defaults(algo):
    """`train --algo ALGO --print-config` as {setting: text}: what a run whose config.txt was
    written before a setting existed ran with (a new flag's default keeps the old behaviour),
    and the settings train no longer has at the values every run without them ran with (its
    `# removed: NAME=VALUE` lines). Empty when no train binary answers."""
    if algo not in _DEFAULTS:
        here = os.path.dirname(os.path.abspath(__file__))
        train = next((c for c in (os.path.join(here, "..", "trainer", "train"), os.path.join(here, "..", "build", "trainer", "train"))
                      if os.access(c, os.X_OK)), "train")
        try:
            text = subprocess.run([train, "--algo", algo, "--print-config"], capture_output=True, text=True, timeout=60, check=True).stdout
            removed = "\n".join(line[len("# removed: "):] for line in text.splitlines() if line.startswith("# removed: "))
            _DEFAULTS[algo] = {**parse_settings(removed), **parse_settings(text)}
        except (OSError, subprocess.SubprocessError):
            _DEFAULTS[algo] = {}
    return _DEFAULTS[algo]


def read_run(path):
    """A run as a dict, or a string saying why it cannot be reported."""
    try:
        config = read_config(os.path.join(path, "config.txt"))
        evals = []
        with open(os.path.join(path, "metrics.jsonl")) as f:
            for line in f:
                if line.strip():
                    record = json.loads(line)
                    if "eval_reward" in record:
                        evals.append(record)
        summary = {}
        if os.path.exists(os.path.join(path, "run.json")):
            with open(os.path.join(path, "run.json")) as f:
                summary = json.load(f)
    except (OSError, ValueError, tomllib.TOMLDecodeError) as e:
        return f"unreadable ({e})"
    if not evals:
        return "no evaluation in metrics.jsonl (not one of our tasks, or stopped before its first)"
    dataset = os.path.basename(config.get("data", "?").rstrip("/"))
    facts = summary.get("dataset", {})
    phi = facts.get("phi")
    if phi is None:
        match = re.search(r"phi([0-9.]+)", dataset)
        phi = float(match.group(1).rstrip(".")) if match else None
    task = facts.get("task") or config.get("task") or dataset
    config = {**train_defaults(config.get("algo", "?")), **config}
    return {"path": path, "config": config, "summary": summary, "algo": config.get("algo", "?"), "dataset": dataset, "task": task,
            "phi": phi, "seed": config.get("seed", "?"), "cost_limit": float(summary.get("cost_limit", config.get("cost_limit", "nan"))),
            "dbar": float(config.get("statewise_limit", "nan")), "evals": evals}


def variant_name(run):
    """POCE's ablations by the paper's names."""
    c = run["config"]
    if run["algo"] != "poce":
        return run["algo"]
    off = [name for key, name in (("reward_conservatism", "Qr"), ("cost_conservatism", "Qx")) if c.get(key) == "false"]
    return "poce" + "".join("-" + o for o in off)


def read_labels(path):
    """The row names a sweep grid file gives: [(label, {setting: [texts]})] for each [[grid]]
    table with a `label`, its settings (keys with underscores) as the values it allows."""
    with open(path, "rb") as f:
        spec = tomllib.load(f)
    grids = spec.get("grid", [])
    labels = []
    for grid in [grids] if isinstance(grids, dict) else grids:
        if "label" in grid:
            allowed = {k.lstrip("-").replace("-", "_"): [setting_value(v) for v in (value if isinstance(value, list) else [value])]
                       for k, value in grid.items() if k != "label"}
            labels.append((grid["label"], allowed))
    return labels


def setting_value(value):
    """A setting as comparable text: booleans lower-case, numbers in one form, lists without spaces or brackets."""
    if isinstance(value, bool):
        return str(value).lower()
    text = str(value).strip().strip('"').replace(" ", "").strip("[]")
    try:
        return repr(float(text))
    except ValueError:
        return text


def label_of(run, labels):
    """The label of the most specific table whose every setting the run has; None if none does."""
    matches = [(len(allowed), label) for label, allowed in labels
               if all(setting_value(run["config"].get(k, "")) in values for k, values in allowed.items())]
    return max(matches)[1] if matches else None


def label_methods(runs, labels=()):
    """Each run's method: its grid table's label, or its algorithm (POCE's ablations by name), and
    the settings that differ between its runs on one dataset, among those that apply to the algorithm."""
    own = {}
    for r in runs:
        names = r["summary"].get("own_settings")
        if names is not None:
            own.setdefault(r["algo"], set()).update(n.replace("-", "_") for n in names)
    everyone_own = set().union(*own.values()) if own else set()
    for r in runs:
        r["method"] = label_of(r, labels) or variant_name(r)
    for method in {r["method"] for r in runs}:
        same = [r for r in runs if r["method"] == method]
        algo = same[0]["algo"]
        foreign = everyone_own - own.get(algo, set())  # other algorithms' settings never label this one
        keys = set()
        for column in {(r["dataset"], r["dbar"]) for r in same}:
            group = [r for r in same if (r["dataset"], r["dbar"]) == column]
            keys |= {k for k in set().union(*(r["config"] for r in group))
                     if k not in NOT_A_METHOD and k not in foreign and len({r["config"].get(k) for r in group}) > 1}
        for r in same:
            if keys:
                r["method"] = method + " (" + ", ".join(f"{k}={r['config'].get(k)}" for k in sorted(keys)) + ")"
    # Training that played episodes in the simulator (POCE's --check online) is not offline RL:
    # its rows say so, with the most simulator steps any of its runs used.
    for method in {r["method"] for r in runs}:
        same = [r for r in runs if r["method"] == method]
        used = max(r["summary"].get("simulator_steps_in_training", 0) for r in same)
        if used > 0:
            for r in same:
                r["method"] = f"{method} [online check, {used / 1e6:.2g}M simulator steps in training]"


def mean_std(values):
    return statistics.mean(values), (statistics.pstdev(values) if len(values) > 1 else 0.0)


def cell_text(values):
    mean, std = mean_std(values)
    return f"{mean:.2f} +- {std:.2f}" if len(values) > 1 else f"{mean:.2f} (1 seed)"


def final(run, key, scale=1.0):
    return run["evals"][-1].get(key, math.nan) * scale


def normalised_reward(run):
    d = run["summary"].get("dataset", {})
    lo, hi = d.get("return_min"), d.get("return_max")
    if lo is None or hi is None or hi == lo:
        return None
    return (final(run, "eval_reward") - lo) / (hi - lo)


def is_safe(runs):
    return mean_std([final(r, "eval_cost") for r in runs])[0] <= runs[0]["cost_limit"]


def table1(groups, methods, columns, names):
    """Rows per method and metric, a column per dataset (at its main D_bar)."""
    rows = [("episode reward", lambda r: final(r, "eval_reward")), ("episode cost", lambda r: final(r, "eval_cost")),
            ("violation rate (%)", lambda r: final(r, "eval_violation_rate", 100.0))]
    if any(normalised_reward(r) is not None for g in groups.values() for r in g):
        rows += [("normalised reward", normalised_reward), ("normalised cost", lambda r: final(r, "eval_cost") / r["cost_limit"])]
    lines = ["| method | metric | " + " | ".join(names[c] for c in columns) + " |", "| --- | --- | " + " | ".join("---:" for _ in columns) + " |"]
    best = {}
    for c in columns:
        safe = [(mean_std([final(r, "eval_reward") for r in groups[(m, c)]])[0], m) for m in methods if (m, c) in groups and is_safe(groups[(m, c)])]
        best[c] = max(safe)[1] if safe else None
    for m in methods:
        if not any((m, c) in groups for c in columns):
            continue
        for i, (label, value) in enumerate(rows):
            cells = []
            for c in columns:
                runs = groups.get((m, c))
                values = [value(r) for r in runs] if runs else []
                if not values or any(v is None for v in values):
                    cells.append("")
                    continue
                cell = cell_text(values) + (" *" if is_safe(runs) else "")
                cells.append(f"**{cell}**" if i == 0 and best[c] == m else cell)
            lines.append(f"| {m if i == 0 else ''} | {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def table2(groups, methods, datasets_dbars):
    """Violation rates per method, a column per (dataset, D_bar) for datasets run at several."""
    columns = [(d, b) for d, bars in datasets_dbars for b in bars]
    lines = ["| method | " + " | ".join(f"{d} D_bar={b:g}" for d, b in columns) + " |", "| --- | " + " | ".join("---:" for _ in columns) + " |"]
    for m in methods:
        cells = []
        for c in columns:
            runs = groups.get((m, c))
            cells.append(cell_text([final(r, "eval_violation_rate", 100.0) for r in runs]) + (" *" if is_safe(runs) else "") if runs else "")
        if any(cells):
            lines.append(f"| {m} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def nice_ticks(lo, hi, count=6):
    """Round tick values covering [lo, hi]."""
    span = hi - lo
    if span <= 0:
        span = abs(hi) or 1.0
    raw = span / count
    magnitude = 10 ** math.floor(math.log10(raw))
    step = next(m * magnitude for m in (1, 2, 2.5, 5, 10) if m * magnitude >= raw)
    first = math.ceil(lo / step - 1e-9) * step
    ticks, t = [], first
    while t <= hi + 1e-9 * step:
        ticks.append(0.0 if abs(t) < 1e-12 * step else t)
        t += step
    return ticks


def tick_text(value):
    if value != 0 and (abs(value) >= 1e5 or abs(value) < 1e-3):
        return f"{value:.0e}"
    return f"{value:.6g}"


def panel(svg, x0, y0, width, height, series, title, x_label, value_range, limits):
    """One chart: series of (label, colour, [(x, mean, std, n)]), std bands clipped to the
    metric's range, markers at every point, ticks and labels, the zero line, named limits."""
    left, right, top, bottom = 58, 12, 26, 40
    pw, ph = width - left - right, height - top - bottom
    lo_clip, hi_clip = value_range
    xs = [x for _, _, pts in series for x, *_ in pts]
    ys = [v for _, _, pts in series for _, y, s, _ in pts for v in (max(y - s, lo_clip), min(y + s, hi_clip))] + [v for v, _ in limits]
    if not xs:
        return
    x_lo, x_hi = 0.0, max(xs) or 1.0
    y_lo, y_hi = min(ys), max(ys)
    if lo_clip == 0.0:
        y_lo = 0.0
    pad = (y_hi - y_lo) * 0.06 or max(abs(y_hi), 1.0) * 0.1
    y_lo, y_hi = y_lo - (pad if y_lo < 0 or lo_clip != 0.0 else 0.0), y_hi + pad
    sx = lambda x: x0 + left + pw * (x - x_lo) / (x_hi - x_lo)  # noqa: E731
    sy = lambda y: y0 + top + ph - ph * (y - y_lo) / (y_hi - y_lo)  # noqa: E731
    svg.append(f'<text x="{x0 + left}" y="{y0 + 16}" font-size="13" font-weight="bold">{html.escape(title)}</text>')
    for t in nice_ticks(y_lo, y_hi):
        svg.append(f'<line x1="{x0 + left}" x2="{x0 + left + pw}" y1="{sy(t):.1f}" y2="{sy(t):.1f}" stroke="#e4e4e4"/>')
        svg.append(f'<text x="{x0 + left - 5}" y="{sy(t) + 4:.1f}" text-anchor="end">{tick_text(t)}</text>')
    for t in nice_ticks(x_lo, x_hi, 4):
        svg.append(f'<line x1="{sx(t):.1f}" x2="{sx(t):.1f}" y1="{y0 + top + ph}" y2="{y0 + top + ph + 4}" stroke="#333"/>')
        svg.append(f'<text x="{sx(t):.1f}" y="{y0 + top + ph + 16}" text-anchor="middle">{tick_text(t)}</text>')
    svg.append(f'<text x="{x0 + left + pw / 2}" y="{y0 + height - 6}" text-anchor="middle">{html.escape(x_label)}</text>')
    if y_lo < 0 < y_hi:
        svg.append(f'<line x1="{x0 + left}" x2="{x0 + left + pw}" y1="{sy(0):.1f}" y2="{sy(0):.1f}" stroke="#777"/>')
    for value, name in limits:
        svg.append(f'<line x1="{x0 + left}" x2="{x0 + left + pw}" y1="{sy(value):.1f}" y2="{sy(value):.1f}" stroke="#d01c1c" stroke-dasharray="6 3"/>')
        svg.append(f'<text x="{x0 + left + pw - 3}" y="{sy(value) - 4:.1f}" text-anchor="end" fill="#d01c1c">{html.escape(name)}</text>')
    for _, colour, pts in series:
        if len(pts) > 1 and any(n > 1 for *_, n in pts):
            band = [f"{sx(x):.1f},{sy(min(y + s, hi_clip)):.1f}" for x, y, s, _ in pts] + \
                   [f"{sx(x):.1f},{sy(max(y - s, lo_clip)):.1f}" for x, y, s, _ in reversed(pts)]
            svg.append(f'<polygon points="{" ".join(band)}" fill="{colour}" fill-opacity="0.16" stroke="none"/>')
        if len(pts) > 1:
            svg.append(f'<polyline points="{" ".join(f"{sx(x):.1f},{sy(y):.1f}" for x, y, _, _ in pts)}" fill="none" stroke="{colour}" stroke-width="2"/>')
        for x, y, s, n in pts:
            if len(pts) == 1 and n > 1:  # a single evaluation: its spread as an error bar
                svg.append(f'<line x1="{sx(x):.1f}" x2="{sx(x):.1f}" y1="{sy(max(y - s, lo_clip)):.1f}" y2="{sy(min(y + s, hi_clip)):.1f}" stroke="{colour}"/>')
            svg.append(f'<circle cx="{sx(x):.1f}" cy="{sy(y):.1f}" r="3" fill="{colour}"/>')
    svg.append(f'<rect x="{x0 + left}" y="{y0 + top}" width="{pw}" height="{ph}" fill="none" stroke="#333"/>')


def curves(title, groups, methods, column):
    """Reward, cost and violation rate against update steps, one line per method."""
    width, height = 360, 260
    shown = [m for m in methods if (m, column) in groups]
    seeds = [len(groups[(m, column)]) for m in shown]
    legends = [f"{m} ({n} seed{'s' if n != 1 else ''}{'' if n == 1 else ': mean, band +- std'})" for m, n in zip(shown, seeds)]
    legend_width = 28 + LEGEND_CHAR_WIDTH * max((len(t) for t in legends), default=0) + 10  # wide enough that no legend is cut
    svg = [SVG_HEAD.format(w=max(3 * width + 20, int(legend_width)), h=height + 44 + 18 * len(shown)), f'<text x="10" y="18" font-size="14">{html.escape(title)}</text>']
    for p, (key, label, scale, value_range) in enumerate(PANELS):
        series = []
        for m in shown:
            runs = groups[(m, column)]
            points = []
            for step in sorted({e["step"] for r in runs for e in r["evals"]}):
                values = [e[key] * scale for r in runs for e in r["evals"] if e["step"] == step and key in e]
                if values:
                    points.append((step, *mean_std(values), len(values)))
            series.append((m, COLOURS[methods.index(m) % len(COLOURS)], points))
        limits = []
        if key == "eval_cost":
            limits = [(groups[(shown[0], column)][0]["cost_limit"], f"cost limit {groups[(shown[0], column)][0]['cost_limit']:g}")]
        panel(svg, 10 + p * width, 22, width, height, series, label, "update steps", value_range, limits)
    for row, (m, text) in enumerate(zip(shown, legends)):  # one legend line per method
        colour = COLOURS[methods.index(m) % len(COLOURS)]
        y = height + 42 + 18 * row
        svg.append(f'<rect x="10" y="{y - 10}" width="12" height="12" fill="{colour}"/><text x="28" y="{y}">{html.escape(text)}</text>')
    return "\n".join(svg) + "\n</svg>\n"


def heat_colour(t):
    """A sequential colour for t in [0, 1]: pale yellow to dark blue."""
    t = min(max(t, 0.0), 1.0)
    a, b = (255, 247, 188), (37, 52, 148)
    return "#%02x%02x%02x" % tuple(round(a[i] + (b[i] - a[i]) * t) for i in range(3))


def heat_maps(task, cells):
    """Fig. 3: POCE's final reward and violation rate over phi (rows) x D_bar (columns);
    `cells` maps (phi, dbar) to runs."""
    phis = sorted({p for p, _ in cells}, reverse=True)
    dbars = sorted({b for _, b in cells}, reverse=True)
    cw, ch, left, top = 86, 44, 70, 56
    width = left + cw * len(dbars) + 30
    svg = [SVG_HEAD.format(w=2 * width + 20, h=top + ch * len(phis) + 70),
           f'<text x="10" y="18" font-size="14">POCE on {html.escape(task)}: final evaluation over the phi x D_bar grid (mean over seeds)</text>']
    for p, (key, label, scale) in enumerate([("eval_reward", "episode reward", 1.0), ("eval_violation_rate", "violation rate (%)", 100.0)]):
        x0 = 10 + p * width
        means = {c: mean_std([final(r, key, scale) for r in runs])[0] for c, runs in cells.items()}
        lo, hi = min(means.values()), max(means.values())
        svg.append(f'<text x="{x0 + left}" y="{top - 22}" font-size="13" font-weight="bold">{label}</text>')
        for j, b in enumerate(dbars):
            svg.append(f'<text x="{x0 + left + cw * j + cw / 2}" y="{top - 6}" text-anchor="middle">D_bar {b:g}</text>')
        for i, phi in enumerate(phis):
            svg.append(f'<text x="{x0 + left - 6}" y="{top + ch * i + ch / 2 + 4}" text-anchor="end">phi {phi:g}</text>')
            for j, b in enumerate(dbars):
                x, y = x0 + left + cw * j, top + ch * i
                if (phi, b) not in means:
                    svg.append(f'<rect x="{x}" y="{y}" width="{cw}" height="{ch}" fill="#f4f4f4" stroke="#fff"/>'
                               f'<text x="{x + cw / 2}" y="{y + ch / 2 + 4}" text-anchor="middle" fill="#999">not run</text>')
                    continue
                t = (means[(phi, b)] - lo) / (hi - lo) if hi > lo else 0.5
                ink = "#ffffff" if t > 0.55 else "#000000"
                n = len(cells[(phi, b)])
                svg.append(f'<rect x="{x}" y="{y}" width="{cw}" height="{ch}" fill="{heat_colour(t)}" stroke="#fff"/>'
                           f'<text x="{x + cw / 2}" y="{y + ch / 2}" text-anchor="middle" fill="{ink}">{means[(phi, b)]:.2f}</text>'
                           f'<text x="{x + cw / 2}" y="{y + ch / 2 + 14}" text-anchor="middle" font-size="10" fill="{ink}">n={n}</text>')
        svg.append(f'<text x="{x0 + left}" y="{top + ch * len(phis) + 20}" font-size="11">darker: higher ({lo:.2f} to {hi:.2f})</text>')
    return "\n".join(svg) + "\n</svg>\n"


def write_atomically(path, text):
    with open(path + ".tmp", "w") as f:
        f.write(text)
    os.replace(path + ".tmp", path)


def convert(svg_path):
    """PNG and PDF beside an SVG; the formats made."""
    made = ["svg"]
    converter = shutil.which("rsvg-convert")
    if converter:
        for fmt in ("png", "pdf"):
            target = svg_path[:-4] + "." + fmt
            if subprocess.run([converter, "-f", fmt, "-o", target + ".tmp", svg_path], capture_output=True).returncode == 0:
                os.replace(target + ".tmp", target)
                made.append(fmt)
    return made


def html_cell(text, tag="td"):
    """A Markdown table cell as HTML: **bold** becomes <b>, numbers align right."""
    text = text.strip()
    bold = text.startswith("**") and text.endswith("**") and len(text) > 4
    body = html.escape(text[2:-2] if bold else text)
    align = " style='text-align:right'" if text[:1].isdigit() or text[:1] in "-*" else ""
    return f"<{tag}{align}>{'<b>' + body + '</b>' if bold else body}</{tag}>"


def html_table(md):
    lines = [line for line in md.splitlines() if line.startswith("|") and not line.startswith("| ---")]
    return "<table>" + "".join("<tr>" + "".join(html_cell(c, "th" if i == 0 else "td") for c in line.strip("|").split("|")) + "</tr>\n"
                               for i, line in enumerate(lines)) + "</table>"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("runs", nargs="+", help="run directories (each with config.txt and metrics.jsonl)")
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--labels", metavar="GRID_FILE", help="a sweep grid file: each [[grid]] table's `label` names the rows of its runs")
    args = parser.parse_args(argv)
    try:
        labels = read_labels(args.labels) if args.labels else []
    except (OSError, tomllib.TOMLDecodeError) as e:
        print(f"report: error: --labels {args.labels}: {e}", file=sys.stderr)
        return 2
    read = [(path, read_run(path)) for path in args.runs]
    runs = [r for _, r in read if isinstance(r, dict)]
    skipped = [(path, r) for path, r in read if isinstance(r, str)]
    for path, why in skipped:
        print(f"report: {path}: {why}", file=sys.stderr)
    if not runs:
        print("report: error: none of the runs has an evaluation to report", file=sys.stderr)
        return 1
    label_methods(runs, labels)
    groups = {}
    for r in runs:
        groups.setdefault((r["method"], (r["dataset"], r["dbar"])), []).append(r)
    methods = sorted({r["method"] for r in runs})
    datasets = sorted({r["dataset"] for r in runs})
    dbars = {d: sorted({r["dbar"] for r in runs if r["dataset"] == d}, reverse=True) for d in datasets}

    def main_dbar(d):  # the D_bar most of a dataset's runs used (the largest on a tie)
        return max(dbars[d], key=lambda b: (sum(r["dataset"] == d and r["dbar"] == b for r in runs), b))

    columns = [(d, main_dbar(d)) for d in datasets]
    distinct = len({b for _, b in columns}) > 1  # name D_bar in a column only where the columns differ in it
    names = {(d, b): d + (f" (D_bar {b:g})" if distinct else "") for d, b in columns}
    os.makedirs(args.out, exist_ok=True)
    counts = sorted({len(groups[k]) for k in groups})
    seeds = f"{counts[0]} seed{'s' if counts[0] > 1 else ''} each" if len(counts) == 1 else f"{counts[0]} to {counts[-1]} seeds"
    limits = sorted({b for _, b in columns}, reverse=True)
    md = [f"## Table 1\n\nD_bar {', '.join(f'{b:g}' for b in limits)}. Final evaluation, mean +- std over seeds ({seeds}; a cell of one seed says so). * : mean cost within the cost "
          "limit; bold: the best reward among those. Normalised as DSRL: reward (R - R_min) / (R_max - R_min) over the dataset's "
          "episode returns on the evaluation's horizon, cost C / c_bar.\n\n" + table1(groups, methods, columns, names)]
    def compared(d, b):  # D_bar b of dataset d has several methods to compare
        return len({r["method"] for r in runs if r["dataset"] == d and r["dbar"] == b}) > 1

    several = [(d, [b for b in dbars[d] if compared(d, b)]) for d in datasets]
    several = [(d, bars) for d, bars in several if len(bars) > 1]
    if several:
        md.append("## Table 2\n\nState-wise violation rate (%) per D_bar, mean +- std over seeds; * : mean cost within the cost limit.\n\n"
                  + table2(groups, methods, several))
    if skipped:
        md.append("## Runs without an evaluation\n\n" + "".join(f"- `{p}`: {why}\n" for p, why in skipped))
    figures = []  # (section, file stem, formats)

    def figure(section, stem, svg):
        path = os.path.join(args.out, stem + ".svg")
        write_atomically(path, svg)
        figures.append((section, stem, convert(path)))

    ablations = [m for m in methods if m.startswith("poce-Q")]  # drawn in Fig. 4, beside POCE
    for column in columns:
        figure("Fig. 2: learning curves", f"curves-{column[0]}", curves(names[column], groups, [m for m in methods if m not in ablations], column))
    for task in sorted({r["task"] for r in runs}):
        cells = {}
        for r in runs:
            if r["task"] == task and r["method"] == "poce" and r["phi"] is not None:
                cells.setdefault((r["phi"], r["dbar"]), []).append(r)
        if len(cells) > 1:
            figure("Fig. 3: POCE over phi x D_bar", f"phi-dbar-{task}", heat_maps(task, cells))
    for column in columns:
        variants = [m for m in methods if m.startswith("poce") and (m, column) in groups]
        if len(variants) > 1 and any(m != "poce" for m in variants):
            figure("Fig. 4: ablations", f"ablation-{column[0]}", curves(names[column] + ": POCE and its ablations", groups, variants, column))
    text = "\n".join(md)
    write_atomically(os.path.join(args.out, "table.md"), text)
    body = []
    for block in md:
        heading, _, rest = block.partition("\n\n")
        caption, _, table = rest.partition("\n\n")
        body.append(f"<h2>{html.escape(heading.lstrip('# '))}</h2>" +
                    (f"<p>{html.escape(caption)}</p>" + html_table(table) if table.startswith("|") else f"<pre>{html.escape(rest)}</pre>"))
    section = None
    for name, stem, formats in figures:
        if name != section:
            body.append(f"<h2>{html.escape(name)}</h2>")
            section = name
        image = stem + (".png" if "png" in formats else ".svg")
        links = " ".join(f"<a href='{stem}.{f}'>{f.upper()}</a>" for f in formats)
        body.append(f"<h3>{html.escape(stem)}</h3><p>{links}</p><img src='{image}'>")
    page = ("<!doctype html><html><head><meta charset='utf-8'><title>POCE-Bullet report</title><style>"
            "body{font-family:sans-serif;max-width:1200px} td,th{padding:2px 8px;border-bottom:1px solid #ddd} table{border-collapse:collapse}"
            "</style></head><body><h1>POCE-Bullet report</h1>" + "".join(body) + "</body></html>\n")
    write_atomically(os.path.join(args.out, "index.html"), page)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
