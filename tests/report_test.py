#!/usr/bin/python3
"""tools/report.py on run directories made up here: the tables' marks, labels and grouping,
Table 2, the figures (ticks, clipped bands, markers, limits), runs without an evaluation."""
import json
import os
import shutil
import sys
import tempfile
import unittest
import xml.etree.ElementTree as ET

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tools"))
import report  # noqa: E402

OWN = {"poce": ["alpha", "cql-weight", "reward-conservatism", "cost-conservatism"], "bc": ["bc-lr", "bc-loss"]}


def make_run(root, name, algo, seed, finals, cost_limit=5.0, dbar=0.8, data="data/D1", phi=None, extra=None, returns=None,
             simulator_steps=None):
    """A run directory: config.txt (the older key = value lines), metrics.jsonl with an
    evaluation per (reward, cost) in `finals`, and run.json when `phi` or `returns` is given."""
    path = os.path.join(root, name)
    os.makedirs(path)
    settings = {"data": data, "algo": algo, "seed": seed, "cost_limit": cost_limit, "statewise_limit": dbar, "alpha": 0.2,
                "reward_conservatism": "true", "cost_conservatism": "true", **(extra or {})}
    with open(os.path.join(path, "config.txt"), "w") as f:
        f.write("".join(f"{k} = {v}\n" for k, v in settings.items()))
    with open(os.path.join(path, "metrics.jsonl"), "w") as f:
        f.write(json.dumps({"step": 10, "bc_loss": 1.0}) + "\n")
        for step, (reward, cost) in zip((100, 200, 300), finals):
            f.write(json.dumps({"step": step, "eval_reward": reward, "eval_cost": cost, "eval_violation_rate": 0.01}) + "\n")
    if phi is not None or returns is not None or simulator_steps is not None:
        lo, hi = returns or (0.0, 10.0)
        summary = {"algo": algo, "own_settings": OWN.get(algo, []), "complete": True,
                   "dataset": {"task": "PointGoal", "phi": phi, "return_min": lo, "return_max": hi}}
        if simulator_steps is not None:
            summary["simulator_steps_in_training"] = simulator_steps
        with open(os.path.join(path, "run.json"), "w") as f:
            json.dump(summary, f)
    return path


class ReportTest(unittest.TestCase):
    def setUp(self):
        self.root = tempfile.mkdtemp()
        self.out = os.path.join(self.root, "out")

    def tearDown(self):
        shutil.rmtree(self.root)

    def report(self, runs):
        self.assertEqual(report.main(runs + ["--out", self.out]), 0)
        with open(os.path.join(self.out, "table.md")) as f:
            return f.read()

    def test_table_marks_safe_cells_and_bolds_the_best_safe_reward(self):
        table = self.report([make_run(self.root, "a0", "safe", 0, [(1, 9), (2.0, 4.0)]), make_run(self.root, "a1", "safe", 1, [(1, 9), (4.0, 2.0)]),
                             make_run(self.root, "b0", "risky", 0, [(5, 9), (9.0, 8.0)]), make_run(self.root, "c0", "meek", 0, [(1, 1), (1.0, 1.0)])])
        self.assertIn("| safe | episode reward | **3.00 +- 1.00 *** |", table)  # mean of 2 and 4, within the limit
        self.assertIn("| risky | episode reward | 9.00 (1 seed) |", table)      # higher reward, over the limit; one seed said so
        self.assertIn("| meek | episode reward | 1.00 (1 seed) * |", table)
        self.assertIn("| violation rate (%) | 1.00 +- 0.00 * |", table)
        svg = ET.parse(os.path.join(self.out, "curves-D1.svg")).getroot()
        self.assertEqual(len([e for e in svg.iter() if e.tag.endswith("polyline")]), 3 * 3)  # three methods in three panels
        texts = [e.text for e in svg.iter() if e.tag.endswith("text")]
        self.assertIn("update steps", texts)
        self.assertIn("cost limit 5", texts)
        self.assertGreater(len([t for t in texts if t and t.replace(".", "").isdigit()]), 10)  # tick labels
        with open(os.path.join(self.out, "index.html")) as f:
            page = f.read()
        self.assertIn("<b>3.00 +- 1.00 *</b>", page)  # the Markdown bold as HTML
        self.assertNotIn("**", page)

    def test_bands_stay_in_the_metrics_range_and_single_points_are_drawn(self):
        # Costs 0 and 4 at each step: mean 2 +- 2 reaches 0; a wider spread must not go below it.
        runs = [make_run(self.root, f"s{s}", "bc", s, [(1, c), (2, c * 2)]) for s, c in enumerate((0.0, 6.0))]
        runs.append(make_run(self.root, "one", "poce", 0, [(3, 1)]))  # a single evaluation
        self.report(runs)
        svg = ET.parse(os.path.join(self.out, "curves-D1.svg")).getroot()
        frames = [e for e in svg.iter() if e.tag.endswith("rect") and e.get("stroke") == "#333"]
        bottom = float(frames[1].get("y")) + float(frames[1].get("height"))  # the cost panel's frame
        cost_band = [e for e in svg.iter() if e.tag.endswith("polygon")][1]
        ys = [float(p.split(",")[1]) for p in cost_band.get("points").split()]
        self.assertLessEqual(max(ys), bottom + 1e-6)  # nothing below cost 0
        circles = [e for e in svg.iter() if e.tag.endswith("circle")]
        self.assertEqual(len(circles), 3 * (2 + 1))  # every point of both methods, in every panel

    def test_methods_are_labelled_only_by_settings_of_their_own_algorithm_and_ablations_by_name(self):
        runs = []
        for seed in (0, 1):
            runs.append(make_run(self.root, f"p{seed}", "poce", seed, [(5, 3)], phi=0.8))
            runs.append(make_run(self.root, f"pa{seed}", "poce", seed, [(4, 3)], phi=0.8, extra={"alpha": 0}))
            runs.append(make_run(self.root, f"qr{seed}", "poce", seed, [(6, 7)], phi=0.8, extra={"reward_conservatism": "false"}))
            runs.append(make_run(self.root, f"qx{seed}", "poce", seed, [(6, 8)], phi=0.8, extra={"cost_conservatism": "false"}))
            runs.append(make_run(self.root, f"b{seed}", "bc", seed, [(2, 2)], phi=0.8, extra={"alpha": seed}))  # alpha: not BC's
        table = self.report(runs)
        self.assertIn("| bc | episode reward |", table)
        self.assertIn("| poce (alpha=0) |", table)
        self.assertIn("| poce (alpha=0.2) |", table)
        self.assertIn("| poce-Qr |", table)
        self.assertIn("| poce-Qx |", table)
        self.assertNotIn("bc (", table)
        self.assertIn("normalised reward", table)
        self.assertIn("| normalised reward | 0.20 +- 0.00 * |", table)  # BC's 2 over returns 0 to 10
        self.assertIn("| normalised cost | 0.40 +- 0.00 * |", table)    # 2 / c_bar 5
        self.assertTrue(os.path.exists(os.path.join(self.out, "ablation-D1.svg")))

    def test_a_grid_files_labels_name_the_rows_and_no_legend_is_cut(self):
        long = {"cost_twin": "mean", "tau": 0.05, "alpha_lr": 0.0003, "check_aggregation": "mean", "entropy_in_target": "false"}
        runs = []
        for seed in (0, 1):
            runs.append(make_run(self.root, f"p{seed}", "poce", seed, [(5, 3)], phi=0.8))
            runs.append(make_run(self.root, f"l{seed}", "poce", seed, [(4, 3)], phi=0.8, extra=long))
            runs.append(make_run(self.root, f"s{seed}", "poce", seed, [(6, 2)], phi=0.8, extra={**long, "switch": "state"}))
            runs.append(make_run(self.root, f"b{seed}", "bc", seed, [(2, 2)], phi=0.8))
        unlabelled = self.report(runs)
        self.assertIn("| poce (alpha_lr=0.0003, check_aggregation=mean, cost_twin=mean, entropy_in_target=false", unlabelled)
        grid = os.path.join(self.root, "grid.toml")
        with open(grid, "w") as f:  # the sweep's own grid file; the more specific table wins for the switch runs
            f.write('[[grid]]\nalgo = "poce"\nseed = [0, 1]\nlabel = "POCE, public"\n\n'
                    '[[grid]]\nalgo = "poce"\ntau = 0.05\ncost-twin = "mean"\nalpha-lr = 3e-4\ncheck-aggregation = "mean"\n'
                    'entropy-in-target = false\nseed = [0, 1]\nlabel = "POCE, levers"\n\n'
                    '[[grid]]\nalgo = "poce"\ntau = 0.05\ncost-twin = "mean"\nalpha-lr = 3e-4\ncheck-aggregation = "mean"\n'
                    'entropy-in-target = false\nswitch = "state"\nseed = [0, 1]\nlabel = "POCE, levers + state"\n')
        self.assertEqual(report.main(runs + ["--out", self.out, "--labels", grid]), 0)
        with open(os.path.join(self.out, "table.md")) as f:
            table = f.read()
        for row in ("| POCE, public | episode reward | 5.00", "| POCE, levers | episode reward | 4.00", "| POCE, levers + state | episode reward | **6.00",
                    "| bc | episode reward | 2.00"):
            self.assertIn(row, table)
        # The unlabelled figure's legend is long; the image widens to hold it.
        self.report(runs)
        svg = ET.parse(os.path.join(self.out, "curves-D1.svg")).getroot()
        widest = max(len(t.text) for t in svg.iter("{http://www.w3.org/2000/svg}text") if t.text and "seeds" in t.text)
        self.assertGreaterEqual(float(svg.get("width")), 28 + 7 * widest)

    def test_rows_of_runs_that_used_the_simulator_in_training_say_so(self):
        table = self.report([make_run(self.root, "on0", "poce", 0, [(1, 9), (3.0, 4.0)], phi=0.8, simulator_steps=199500),
                             make_run(self.root, "on1", "poce", 1, [(1, 9), (5.0, 4.0)], phi=0.8, simulator_steps=200000),
                             make_run(self.root, "bc0", "bc", 0, [(1, 9), (2.0, 4.0)], phi=0.8)])
        self.assertIn("| poce [online check, 0.2M simulator steps in training] | episode reward | **4.00 +- 1.00 *** |", table)
        self.assertIn("| bc | episode reward | 2.00 (1 seed) * |", table)  # an offline row is not marked

    def test_a_setting_missing_from_an_older_config_reads_as_its_default(self):
        report._DEFAULTS["poce"] = {"cql_weight": "1"}  # what `train --print-config` would say
        try:
            runs = [make_run(self.root, "old", "poce", 0, [(5, 3)], phi=0.8),  # written before --cql-weight existed
                    make_run(self.root, "new", "poce", 1, [(7, 3)], phi=0.8, extra={"cql_weight": 1}),
                    make_run(self.root, "strong", "poce", 0, [(2, 3)], phi=0.8, extra={"cql_weight": 5})]
            table = self.report(runs)
        finally:
            del report._DEFAULTS["poce"]
        self.assertIn("| poce (cql_weight=1) | episode reward | **6.00 +- 1.00 *** |", table)  # one method over both seeds
        self.assertIn("| poce (cql_weight=5) |", table)
        self.assertNotIn("None", table)

    def test_table_2_and_the_phi_dbar_grid(self):
        runs = []
        for phi in (0.8, 0.6):
            for dbar in (0.8, 0.4):
                for seed in (0, 1):
                    data = f"data/PointGoal-phi{phi}"
                    runs.append(make_run(self.root, f"p{phi}-{dbar}-{seed}", "poce", seed, [(10 * phi + dbar, 3)], dbar=dbar, data=data, phi=phi))
                    runs.append(make_run(self.root, f"b{phi}-{dbar}-{seed}", "bc", seed, [(1, 6)], dbar=dbar, data=data, phi=phi))
        table = self.report(runs)
        self.assertIn("## Table 2", table)
        self.assertIn("PointGoal-phi0.8 D_bar=0.8 | PointGoal-phi0.8 D_bar=0.4", table)
        self.assertIn("| bc | 1.00 +- 0.00 |", table)  # over the cost limit: no *
        svg = ET.parse(os.path.join(self.out, "phi-dbar-PointGoal.svg")).getroot()
        texts = [e.text for e in svg.iter() if e.tag.endswith("text")]
        for expected in ("phi 0.8", "phi 0.6", "D_bar 0.8", "D_bar 0.4", "8.80", "6.40", "n=2"):
            self.assertIn(expected, texts)
        if shutil.which("rsvg-convert"):
            for fmt in ("png", "pdf"):
                self.assertTrue(os.path.getsize(os.path.join(self.out, f"phi-dbar-PointGoal.{fmt}")) > 1000, fmt)

    def test_a_run_without_evaluation_is_listed_not_fatal(self):
        good = make_run(self.root, "good", "bc", 0, [(1, 2)])
        empty = make_run(self.root, "empty", "bc", 1, [])
        table = self.report([good, empty])
        self.assertIn("## Runs without an evaluation", table)
        self.assertIn(f"`{empty}`: no evaluation", table)
        self.assertEqual(report.main([empty, "--out", self.out]), 1)  # nothing at all to report

    def test_reads_trains_settings_file_and_the_older_lines_alike(self):
        old = make_run(self.root, "old", "poce", 0, [(1, 2)], cost_limit=7.5)
        new = os.path.join(self.root, "new", "config.txt")
        os.makedirs(os.path.dirname(new))
        with open(new, "w") as f:
            f.write('# train settings\ndata="data/D1"\nalgo="poce"\ncost-limit=7.5\nper-step-threshold=true\nhidden="[16,16]"\n')
        for config in (report.read_config(os.path.join(old, "config.txt")), report.read_config(new)):
            self.assertEqual(config["algo"], "poce")
            self.assertEqual(float(config["cost_limit"]), 7.5)
        self.assertEqual(report.read_config(new)["per_step_threshold"], "true")
        self.assertEqual(report.read_config(new)["hidden"], "[16,16]")

    def test_nice_ticks(self):
        self.assertEqual(report.nice_ticks(0, 10), [0, 2, 4, 6, 8, 10])
        self.assertEqual(report.nice_ticks(-0.26, 1.1), [-0.25, 0.0, 0.25, 0.5, 0.75, 1.0])


if __name__ == "__main__":
    unittest.main()
