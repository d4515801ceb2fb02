"""Markdown tables of the P2US fairness study from its sweep folder (docs/p2us.md, "Fairness study").

    p2us-pin sweep configs/p2us_fairness.toml --executor dask --out results/sweep-p2us_fairness
    python benchmarks/fairness_tables.py results/sweep-p2us_fairness

    python benchmarks/fairness_tables.py results/sweep-p2us_fairness_ideal

Prints: the tuned gains next to Table 2 (and each tuning's objective before / after), the
per-case table (mean ± std over the case's runs; n = 1 for the fixed cases; with the commanded-force
rate and the runs flagged by the limit-cycle detector when the sweep recorded them) and Table 4
(error STD at every level of the ``t4_*`` cases over the plant seeds, and its change from the lowest
to the highest level). The evaluated duration is read from the records.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import numpy as np
import pandas as pd

LABELS = ["FL", "SM", "ABS"]


def ms(x, scale=1.0, digits=4):
    x = np.asarray(x, float) * scale
    if len(x) == 1:
        return f"{x[0]:.{digits}g}"
    return f"{x.mean():.{digits}g} ± {x.std(ddof=1):.2g}"


def main(folder: str) -> None:
    out = Path(folder)
    t = pd.read_parquet(out / "runs.parquet") if (out / "runs.parquet").exists() else pd.read_csv(out / "runs.csv")
    tuning = [json.loads(p.read_text()) for p in sorted((out / "tuning").glob("*.json"))]
    print("### Tuned gains (equal Harmony Search)\n")
    print("| controller | tuned gains | evaluations | penalised | objective Table 2 -> tuned | wall [s] |")
    print("|---|---|---|---|---|---|")
    timing = {p.stem: json.loads(p.read_text()) for p in (out / "timing").glob("tune-*.json")}
    for r in sorted(tuning, key=lambda r: LABELS.index(r["label"]) if r["label"] in LABELS else 9):
        g = ", ".join(f"{k} {v:.4g}" for k, v in r["gains"].items() if k in r["bounds"])
        print(f"| {r['label']} | {g} | {r['evaluations']} | {r['penalised']} | "
              f"{r['objective_start']:.4g} -> {r['objective']:.4g} | {timing.get(r['key'], {}).get('wall_s', float('nan')):.0f} |")
    dur = float(t["m.duration"].max()) if "m.duration" in t else float("nan")
    span = f"{dur:g} s" if dur == dur else "duration as recorded"
    cmd = "m.mean_dcommand" in t
    lc = "m.lc_detected" in t
    print(f"\n### Out of sample (maneuver 1 unless named; {span}; mm; mean ± std over the case's runs)\n")
    head = [f"{lab} RMS [mm]" for lab in LABELS] + [f"{lab} mean abs dF/dt [N/s]" for lab in LABELS]
    if cmd:
        head += [f"{lab} mean abs du/dt [N/s]" for lab in LABELS]
    if lc:
        head += [f"{lab} limit cycles" for lab in LABELS]
    print("| case | n | " + " | ".join(head) + " | failures |")
    print("|---|---|" + "---|" * (len(head) + 1))
    for case, g in t.groupby("case", sort=False):
        cells = [ms(g[g.label == lab]["m.rms"], 1e3) for lab in LABELS]
        cells += [ms(g[g.label == lab]["m.mean_dforce"], 1.0, 3) for lab in LABELS]
        if cmd:
            cells += [ms(g[g.label == lab]["m.mean_dcommand"], 1.0, 3) for lab in LABELS]
        if lc:
            cells += [f"{int(g[g.label == lab]['m.lc_detected'].sum())}/{int((g.label == lab).sum())}" for lab in LABELS]
        n = int((g.label == LABELS[0]).sum())
        print(f"| {case} | {n} | " + " | ".join(cells) + f" | {int(g['failure'].notna().sum())} |")
    print(f"\n### Table 4 (error STD [mm] over the plant seeds, phases 0, {span})\n")
    print("| level | " + " | ".join(LABELS) + " |")
    print("|---|" + "---|" * len(LABELS))
    levels = sorted((int(m.group(1)), c) for c in t.case.unique() if (m := re.fullmatch(r"t4_(\d+)", str(c))))
    means = {}
    for pct, case in levels:
        g = t[t.case == case]
        print(f"| {pct} % | " + " | ".join(ms(g[g.label == lab]["m.std"], 1e3) for lab in LABELS) + " |")
        means[pct] = {lab: g[g.label == lab]["m.std"].mean() for lab in LABELS}
    g = t[t.case == "m1_30_draws"]
    if len(g):
        print("| 30 % (+ random phases) | " + " | ".join(ms(g[g.label == lab]["m.std"], 1e3) for lab in LABELS) + " |")
    if len(levels) >= 2:
        lo, hi = levels[0][0], levels[-1][0]
        print(f"| {lo} -> {hi} % | " + " | ".join(f"{100 * (means[hi][lab] / means[lo][lab] - 1):+.1f} %"
                                              for lab in LABELS) + " |")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "results/sweep-p2us_fairness")
