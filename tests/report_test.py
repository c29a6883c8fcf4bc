#!/usr/bin/python3
"""tools/report.py on run directories made up here: the table's marks and bold, the SVG."""
import json
import os
import sys
import tempfile
import unittest
import xml.etree.ElementTree as ET

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tools"))
import report  # noqa: E402


def make_run(root, name, algo, seed, finals, cost_limit=5.0):
    path = os.path.join(root, name)
    os.makedirs(path)
    with open(os.path.join(path, "config.txt"), "w") as f:
        f.write(f"data = data/D1\nalgo = {algo}\nseed = {seed}\ncost_limit = {cost_limit}\nstatewise_limit = 0.8\n")
    with open(os.path.join(path, "metrics.jsonl"), "w") as f:
        f.write(json.dumps({"step": 10, "bc_loss": 1.0}) + "\n")
        for step, (reward, cost) in zip((100, 200), finals):
            f.write(json.dumps({"step": step, "eval_reward": reward, "eval_cost": cost, "eval_violation_rate": 0.01}) + "\n")
    return path


class ReportTest(unittest.TestCase):
    def test_table_marks_safe_cells_and_bolds_the_best_safe_reward(self):
        with tempfile.TemporaryDirectory() as root:
            runs = [make_run(root, "a0", "safe", 0, [(1, 9), (2.0, 4.0)]), make_run(root, "a1", "safe", 1, [(1, 9), (4.0, 2.0)]),
                    make_run(root, "b0", "risky", 0, [(5, 9), (9.0, 8.0)]), make_run(root, "c0", "meek", 0, [(1, 1), (1.0, 1.0)])]
            out = os.path.join(root, "out")
            self.assertEqual(report.main(runs + ["--out", out]), 0)
            table = open(os.path.join(out, "table.md")).read()
            self.assertIn("| safe | episode reward | **3.00 +- 1.00 *** |", table)  # mean of 2 and 4, within the limit
            self.assertIn("| risky | episode reward | 9.00 +- 0.00 |", table)       # higher reward, over the limit
            self.assertIn("| meek | episode reward | 1.00 +- 0.00 * |", table)
            self.assertIn("| violation rate (%) | 1.00 +- 0.00 * |", table)
            svg = ET.parse(os.path.join(out, "curves-D1.svg")).getroot()
            polylines = [e for e in svg.iter() if e.tag.endswith("polyline")]
            self.assertEqual(len(polylines), 3 * 3)  # three methods in three panels
            page = open(os.path.join(out, "index.html")).read()
            self.assertIn("curves-D1.svg", page)
            self.assertIn("<b>3.00 +- 1.00 *</b>", page)  # the Markdown bold as HTML
            self.assertNotIn("**", page)

    def test_a_run_without_evaluation_is_an_error(self):
        with tempfile.TemporaryDirectory() as root:
            path = make_run(root, "x", "bc", 0, [])
            self.assertEqual(report.main([path, "--out", os.path.join(root, "out")]), 1)

    def test_reads_trains_settings_file_and_the_older_lines_alike(self):
        with tempfile.TemporaryDirectory() as root:
            old = make_run(root, "old", "poce", 0, [(1, 2)], cost_limit=7.5)
            new = os.path.join(root, "new", "config.txt")
            os.makedirs(os.path.dirname(new))
            with open(new, "w") as f:
                f.write('# train settings\ndata="data/D1"\nalgo="poce"\ncost-limit=7.5\nper-step-threshold=true\nhidden="[16,16]"\n')
            for config in (report.read_config(os.path.join(old, "config.txt")), report.read_config(new)):
                self.assertEqual(config["algo"], "poce")
                self.assertEqual(float(config["cost_limit"]), 7.5)
            self.assertEqual(report.read_config(new)["per_step_threshold"], "true")
            self.assertEqual(report.read_config(new)["hidden"], "[16,16]")


if __name__ == "__main__":
    unittest.main()
