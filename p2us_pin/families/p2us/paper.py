"""Published figures of Mazare & Taghizadeh 2019 and side-by-side tables with our results.

Registered as the comparison source ``mazare2019`` (``[comparison] source = "mazare2019"``, ``case`` one
of ``maneuver1`` (Fig. 10, Table 3), ``maneuver2`` (Fig. 13, Table 5) or ``uncertainty`` (Table 4,
with the maneuver 1 cells)).

Units as published (presumably m and s; the error norm is not stated, we use the Euclidean
end-effector position error): ITAE [m s^2], IASE [m^2 s], ITASE [m^2 s^2], STD [m], RMS [mm].
``ratio`` = ours / paper (None where the paper gives no number).
"""

from __future__ import annotations

import math

LEVELS = (0.05, 0.15, 0.25, 0.35)

#: {quantity: {controller: value}}; RMS figures in mm
PAPER = {
    "maneuver1": {
        "rms_mm": {"SM": 2.354, "ABS": 0.7007},
        "itae": {"FL": 0.075386, "SM": 0.048203, "ABS": 0.008611},
        "iase": {"FL": 0.000957, "SM": 0.000408, "ABS": 0.00001},
        "itase": {"FL": 0.001339, "SM": 0.000559, "ABS": 0.000019},
    },
    "maneuver2": {
        "rms_mm": {"SM": 2.652, "ABS": 1.520},
        "itae": {"FL": 0.079069, "SM": 0.045551, "ABS": 0.015567},
        "iase": {"FL": 0.001067, "SM": 0.000067, "ABS": 0.000023},
        "itase": {"FL": 0.001483, "SM": 0.000076, "ABS": 0.000043},
    },
    # Table 4: error STD [m] at 5 / 15 / 25 / 35 % uncertainty (maneuver 1)
    "uncertainty_std": {
        "FL": (0.00548, 0.02907, 0.06569, 0.09652),
        "SM": (0.000847, 0.000849, 0.000871, 0.000951),
        "ABS": (0.000075, 0.000075, 0.000075, 0.000075),
    },
}
TABLE_NAMES = {"maneuver1": ("Fig. 10", "Table 3"), "maneuver2": ("Fig. 13", "Table 5")}


def _row(quantity, ctrl, ours, paper):
    ratio = None
    if ours is not None and paper not in (None, 0) and math.isfinite(ours):
        ratio = ours / paper
    return {"quantity": quantity, "controller": ctrl, "ours": ours, "paper": paper, "ratio": ratio}


def _canon(label: str) -> str:
    return label.upper()


def _paper_key(label: str) -> str:
    """Published controller a label is compared with: FL, SM, ABS, or ABS for variants "ABS-..."."""
    return "ABS" if label.startswith("ABS-") else label


def _labels(*dicts) -> list[str]:
    """FL, SM, ABS, then any ABS variant ("ABS-HS": re-tuned gains) present in the given dicts."""
    extra = sorted({k for d in dicts for k in d if k.startswith("ABS-")})
    return ["FL", "SM", "ABS", *extra]


CASES = ("maneuver1", "maneuver2", "uncertainty")


def paper_table(case: str, metrics_by_label: dict, sweep: dict | None = None) -> list[dict]:
    """Rows {"quantity", "controller", "ours", "paper", "ratio"} for every published cell of ``case``.

    ``metrics_by_label``: {label: metrics dict of :func:`p2us_pin.metrics.tracking_metrics`} (labels
    matched case-insensitively to FL / SM / ABS; a label "ABS-<tag>", e.g. ABS-HS with re-tuned
    gains, gets extra rows compared with the paper's ABS cell); ``sweep``: the dict of
    :func:`p2us_pin.study.uncertainty_sweep` (Table 4). Uncertainty scenarios also compare the
    maneuver 1 cells when metrics are given.
    """
    if case not in CASES:
        raise ValueError(f"unknown case '{case}' of mazare2019; use one of {', '.join(CASES)}")
    kind = case
    ours = {_canon(k): v for k, v in (metrics_by_label or {}).items()}
    rows: list[dict] = []
    man = "maneuver1" if kind == "uncertainty" else kind
    if man is not None and ours:
        fig, tab = TABLE_NAMES[man]
        pub = PAPER[man]
        labels = _labels(ours)
        for c in labels:
            m = ours.get(c)
            val = None if m is None else 1e3 * m["rms"]
            rows.append(_row(f"{man} RMS error [mm] ({fig})", c, val, pub["rms_mm"].get(_paper_key(c))))
        for q, key in (("ITAE", "itae"), ("IASE", "iase"), ("ITASE", "itase")):
            for c in labels:
                m = ours.get(c)
                rows.append(_row(f"{tab} {q}", c, None if m is None else m[key], pub[key].get(_paper_key(c))))
    if sweep is not None:
        levels = [float(x) for x in sweep.get("levels", [])]
        sc = {_canon(k): v for k, v in sweep.get("controllers", {}).items()}
        for c in _labels(sc):
            for i, lvl in enumerate(LEVELS):
                val = None
                if c in sc:
                    for j, l2 in enumerate(levels):
                        if abs(l2 - lvl) < 1e-9:
                            val = sc[c]["std"][j]
                rows.append(_row(f"Table 4 error STD [m] at {round(100 * lvl)} %", c, val,
                                 PAPER["uncertainty_std"][_paper_key(c)][i]))
    return rows


def format_table(rows: list[dict]) -> str:
    """Plain-text table of paper_table rows."""
    def f(x):
        if x is None:
            return "-"
        return f"{x:.4g}"

    head = f"{'quantity':<38} {'ctrl':<6} {'ours':>11} {'paper':>11} {'ratio':>9}"
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(f"{r['quantity']:<38} {r['controller']:<6} {f(r['ours']):>11} {f(r['paper']):>11} {f(r['ratio']):>9}")
    return "\n".join(lines)


class Mazare2019:
    """The comparison source ``mazare2019`` (see the module docstring)."""

    title = "Mazare & Taghizadeh 2019"
    cases = CASES
    module = ""

    def rows(self, case: str, metrics_by_label: dict, sweep: dict | None = None) -> list[dict]:
        return paper_table(case, metrics_by_label, sweep)

    def format(self, rows: list[dict]) -> str:
        return format_table(rows)
