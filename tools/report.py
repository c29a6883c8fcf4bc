#!/usr/bin/python3
"""report: tables and learning curves from run directories alone.

    /usr/bin/python3 tools/report.py RUN_DIR... --out DIR

Writes DIR/table.md (the paper's layout: method x dataset, reward / cost / violation rate,
mean +- std over seeds of each run's final evaluation; cells within the cost limit marked
with *, the best reward among them in bold), DIR/curves-DATASET.svg (reward, cost and
violation rate against update steps: mean line and std band over seeds, the limits as
dashed lines) and DIR/index.html showing both. Standard library only.
"""
import argparse
import html
import json
import os
import statistics
import sys
import tomllib

COLOURS = ["#1f4fbf", "#d0621c", "#2a9d3a", "#8e3bbf", "#b5a000", "#17a2b8", "#d01c6b"]
PANELS = [("eval_reward", "episode reward", 1.0), ("eval_cost", "episode cost", 1.0), ("eval_violation_rate", "violation rate (%)", 100.0)]


def read_config(path):
    """A run's config.txt as {setting: text}: train's settings file (TOML keyed by flag,
    cost-limit) or the older "key = value" lines; keys with underscores either way."""
    with open(path) as f:
        text = f.read()
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        raw = dict(line.split(" = ", 1) for line in text.splitlines() if " = " in line)
    return {k.replace("-", "_"): (str(v).lower() if isinstance(v, bool) else str(v)) for k, v in raw.items()}


def read_run(path):
    config = read_config(os.path.join(path, "config.txt"))
    evals = []
    with open(os.path.join(path, "metrics.jsonl")) as f:
        for line in f:
            record = json.loads(line)
            if "eval_reward" in record:
                evals.append(record)
    if not evals:
        raise ValueError(f"{path}: metrics.jsonl has no evaluation")
    return {"path": path, "config": config, "algo": config.get("algo", "?"), "dataset": os.path.basename(config.get("data", "?").rstrip("/")),
            "seed": config.get("seed", "?"), "cost_limit": float(config.get("cost_limit", "nan")),
            "statewise_limit": float(config.get("statewise_limit", "nan")), "evals": evals}


def mean_std(values):
    return statistics.mean(values), (statistics.pstdev(values) if len(values) > 1 else 0.0)


def table(groups, methods, datasets):
    lines = ["| method | metric | " + " | ".join(datasets) + " |", "| --- | --- | " + " | ".join("---:" for _ in datasets) + " |"]
    best = {}
    for d in datasets:
        safe = [(mean_std([r["evals"][-1]["eval_reward"] for r in groups[(m, d)]])[0], m) for m in methods
                if (m, d) in groups and mean_std([r["evals"][-1]["eval_cost"] for r in groups[(m, d)]])[0] <= groups[(m, d)][0]["cost_limit"]]
        best[d] = max(safe)[1] if safe else None
    for m in methods:
        for key, label, scale in PANELS:
            cells = []
            for d in datasets:
                runs = groups.get((m, d))
                if not runs:
                    cells.append("")
                    continue
                mean, std = mean_std([r["evals"][-1][key] * scale for r in runs])
                cost = mean_std([r["evals"][-1]["eval_cost"] for r in runs])[0]
                cell = f"{mean:.2f} +- {std:.2f}"
                if cost <= runs[0]["cost_limit"]:
                    cell += " *"
                if key == "eval_reward" and best[d] == m:
                    cell = f"**{cell}**"
                cells.append(cell)
            lines.append(f"| {m if key == 'eval_reward' else ''} | {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def curves(dataset, groups, methods):
    width, height, left, top = 340, 230, 55, 45
    shown = [m for m in methods if (m, dataset) in groups]
    svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{3 * width + 20}" height="{height + 40 + 18 * (len(shown) + 1)}" font-family="sans-serif" font-size="12">',
           f'<rect width="100%" height="100%" fill="#fbfbf8"/><text x="10" y="18" font-size="14">{html.escape(dataset)}</text>']
    for p, (key, label, scale) in enumerate(PANELS):
        x0 = 10 + p * width
        series = []
        for i, m in enumerate(methods):
            runs = groups.get((m, dataset))
            if not runs:
                continue
            steps = sorted({e["step"] for r in runs for e in r["evals"]})
            points = []
            for s in steps:
                values = [e[key] * scale for r in runs for e in r["evals"] if e["step"] == s]
                points.append((s, *mean_std(values)))
            series.append((m, COLOURS[i % len(COLOURS)], points))
        limits = []
        if key == "eval_cost":
            limits = [groups[(m, dataset)][0]["cost_limit"] for m in methods if (m, dataset) in groups][:1]
        all_y = [y + s for _, _, pts in series for _, y, s in pts] + [y - s for _, _, pts in series for _, y, s in pts] + limits
        all_x = [x for _, _, pts in series for x, _, _ in pts]
        if not all_x:
            continue
        y_lo, y_hi = min(all_y + [0.0]), max(all_y + [1e-9])
        x_hi = max(all_x)
        pw, ph = width - left - 15, height - 40

        def sx(x):
            return x0 + left + pw * x / max(x_hi, 1)

        def sy(y):
            return top + ph - ph * (y - y_lo) / max(y_hi - y_lo, 1e-9)

        svg.append(f'<rect x="{x0 + left}" y="{top}" width="{pw}" height="{ph}" fill="none" stroke="#999"/>')
        svg.append(f'<text x="{x0 + left}" y="{top - 6}">{label}</text>')
        svg.append(f'<text x="{x0 + left - 4}" y="{top + 10}" text-anchor="end">{y_hi:.2f}</text>')
        svg.append(f'<text x="{x0 + left - 4}" y="{top + ph}" text-anchor="end">{y_lo:.2f}</text>')
        svg.append(f'<text x="{x0 + left + pw}" y="{top + ph + 14}" text-anchor="end">{x_hi} steps</text>')
        for limit in limits:
            svg.append(f'<line x1="{x0 + left}" x2="{x0 + left + pw}" y1="{sy(limit):.1f}" y2="{sy(limit):.1f}" stroke="#d01c1c" stroke-dasharray="5 3"/>')
        for m, colour, pts in series:
            band = [f"{sx(x):.1f},{sy(y + s):.1f}" for x, y, s in pts] + [f"{sx(x):.1f},{sy(y - s):.1f}" for x, y, s in reversed(pts)]
            svg.append(f'<polygon points="{" ".join(band)}" fill="{colour}" fill-opacity="0.18" stroke="none"/>')
            svg.append(f'<polyline points="{" ".join(f"{sx(x):.1f},{sy(y):.1f}" for x, y, _ in pts)}" fill="none" stroke="{colour}" stroke-width="2"/>')
    for row, m in enumerate(shown):  # one legend line per method: labels can be long
        colour = COLOURS[methods.index(m) % len(COLOURS)]
        y = height + 30 + 18 * row
        svg.append(f'<rect x="10" y="{y - 10}" width="12" height="12" fill="{colour}"/><text x="28" y="{y}">{html.escape(m)}</text>')
    svg.append(f'<text x="10" y="{height + 30 + 18 * len(shown)}" fill="#d01c1c">dashed: cost limit</text>')
    return "\n".join(svg) + "\n</svg>\n"


def html_cell(text, tag="td"):
    """A Markdown table cell as HTML: **bold** becomes <b>, numbers align right."""
    text = text.strip()
    bold = text.startswith("**") and text.endswith("**") and len(text) > 4
    body = html.escape(text[2:-2] if bold else text)
    align = " style='text-align:right'" if text[:1].isdigit() or text[:1] in "-*" else ""
    return f"<{tag}{align}>{'<b>' + body + '</b>' if bold else body}</{tag}>"


def write_atomically(path, text):
    with open(path + ".tmp", "w") as f:
        f.write(text)
    os.replace(path + ".tmp", path)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("runs", nargs="+", help="run directories (each with config.txt and metrics.jsonl)")
    parser.add_argument("--out", required=True, help="output directory")
    args = parser.parse_args(argv)
    try:
        runs = [read_run(r) for r in args.runs]
    except (OSError, ValueError, json.JSONDecodeError) as e:
        print(f"report: error: {e}", file=sys.stderr)
        return 1
    # Runs of one algorithm with different settings are different methods: label them by
    # the settings that differ (seeds, data and the task aside).
    for algo in {r["algo"] for r in runs}:
        same = [r for r in runs if r["algo"] == algo]
        keys = set()
        for dataset in {r["dataset"] for r in same}:  # what differs between runs on one dataset
            group = [r for r in same if r["dataset"] == dataset]
            keys |= {k for k in set().union(*(r["config"] for r in group))
                     if k not in ("seed", "data", "task", "threads", "out") and len({r["config"].get(k) for r in group}) > 1}
        keys = sorted(keys)
        for r in same:
            if keys:
                r["algo"] = algo + " (" + ", ".join(f"{k}={r['config'].get(k)}" for k in keys) + ")"
    groups = {}
    for r in runs:
        groups.setdefault((r["algo"], r["dataset"]), []).append(r)
    methods = sorted({r["algo"] for r in runs})
    datasets = sorted({r["dataset"] for r in runs})
    os.makedirs(args.out, exist_ok=True)
    md = table(groups, methods, datasets)
    counts = {len(g) for g in groups.values()}
    seeds = (f"{counts.pop()} seeds each" if len(counts) == 1 else
             ", ".join(f"{m}/{d}: {len(g)}" for (m, d), g in sorted(groups.items())))
    md = (f"Final evaluation, mean +- std over seeds ({seeds}). * : within the cost limit; bold: best reward among those.\n\n" + md)
    write_atomically(os.path.join(args.out, "table.md"), md)
    figures = []
    for d in datasets:
        name = f"curves-{d}.svg"
        write_atomically(os.path.join(args.out, name), curves(d, groups, methods))
        figures.append(name)
    lines = [line for line in md.splitlines() if line.startswith("|") and not line.startswith("| ---")]
    rows = "".join("<tr>" + "".join(html_cell(c, "th" if i == 0 else "td") for c in line.strip("|").split("|")) + "</tr>\n"
                   for i, line in enumerate(lines))
    page = ("<!doctype html><html><head><meta charset='utf-8'><title>POCE-Bullet report</title><style>"
            "body{font-family:sans-serif} td,th{padding:2px 8px;border-bottom:1px solid #ddd} table{border-collapse:collapse}</style></head><body>"
            f"<h1>POCE-Bullet report</h1><p>{html.escape(md.splitlines()[0])}</p><table>{rows}</table>"
            + "".join(f"<h2>{html.escape(f)}</h2><img src='{f}'>" for f in figures) + "</body></html>\n")
    write_atomically(os.path.join(args.out, "index.html"), page)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
