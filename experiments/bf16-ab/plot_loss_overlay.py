"""Loss curves of two sets of runs overlaid, one panel per metric (mean over seeds, each seed
faint), as SVG: how the bf16 and fp32 runs of one protocol compare.
Usage: plot_loss_overlay.py OUT.svg LABEL=RUNS_DIR LABEL=RUNS_DIR METRIC... (RUNS_DIR holds
ALGO-seedN run directories; METRIC is ALGO:KEY, e.g. poce:reward_critic_loss)."""
import glob
import json
import sys

out, sets, metrics = sys.argv[1], [a.split("=", 1) for a in sys.argv[2:4]], sys.argv[4:]
colours = ["#1f77b4", "#d62728"]
W, H, PAD = 360, 220, 48


def series(runs_dir, algo, key):
    curves = []
    for path in sorted(glob.glob(f"{runs_dir}/{algo}-seed*/metrics.jsonl")):
        points = [(l["step"], l[key]) for l in map(json.loads, open(path)) if key in l and l[key] is not None]
        if points:
            curves.append(points)
    return curves


panels = []
for index, metric in enumerate(metrics):
    algo, key = metric.split(":", 1)
    data = [(label, series(d, algo, key)) for label, d in sets]
    values = [v for _, curves in data for c in curves for _, v in c]
    steps = [s for _, curves in data for c in curves for s, _ in c]
    if not values:
        continue
    lo, hi, right = min(values), max(values), max(steps)
    hi = hi if hi > lo else lo + 1
    x0, y0 = (index % 2) * (W + 20), (index // 2) * (H + 20)
    sx = lambda s: x0 + PAD + (W - PAD - 10) * s / right
    sy = lambda v: y0 + H - PAD + (-(H - PAD - 20)) * (v - lo) / (hi - lo)
    g = [f'<rect x="{x0}" y="{y0}" width="{W}" height="{H}" fill="white" stroke="#ccc"/>',
         f'<text x="{x0 + W / 2}" y="{y0 + 14}" text-anchor="middle" font-size="12">{algo}: {key}</text>',
         f'<line x1="{sx(0)}" y1="{sy(lo)}" x2="{sx(right)}" y2="{sy(lo)}" stroke="black"/>',
         f'<line x1="{sx(0)}" y1="{sy(lo)}" x2="{sx(0)}" y2="{sy(hi)}" stroke="black"/>']
    for frac in (0, 0.5, 1):
        v, s = lo + frac * (hi - lo), frac * right
        g.append(f'<text x="{sx(0) - 4}" y="{sy(v) + 4}" text-anchor="end" font-size="10">{v:.3g}</text>')
        g.append(f'<text x="{sx(s)}" y="{sy(lo) + 14}" text-anchor="middle" font-size="10">{s:.0f}</text>')
    g.append(f'<text x="{x0 + W / 2}" y="{y0 + H - 8}" text-anchor="middle" font-size="10">update step</text>')
    for colour, (label, curves) in zip(colours, data):
        for c in curves:
            pts = " ".join(f"{sx(s):.1f},{sy(v):.1f}" for s, v in c)
            g.append(f'<polyline points="{pts}" fill="none" stroke="{colour}" stroke-opacity="0.6" stroke-width="1"/>')
    for i, (label, _) in enumerate(data):
        g.append(f'<text x="{x0 + W - 12}" y="{y0 + 30 + 14 * i}" text-anchor="end" font-size="11" fill="{colours[i]}">{label}</text>')
    panels.append("\n".join(g))
rows = (len(panels) + 1) // 2
svg = (f'<svg xmlns="http://www.w3.org/2000/svg" width="{2 * W + 20}" height="{rows * (H + 20)}" font-family="sans-serif">\n'
       + "\n".join(panels) + "\n</svg>\n")
open(out, "w").write(svg)
print(f"{out}: {len(panels)} panels")
