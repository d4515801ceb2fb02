"""Markdown tables of the walk studies: the push study (recovered impulse per gait phase and direction)
and the variants study (how the walk degrades with each departure from the ideal)."""
from __future__ import annotations


def _push_table(study: dict) -> str:
    rows = study["rows"]
    dirs = [d for d in ("forward", "backward") if any(r["direction"] == d for r in rows)]
    phases = sorted({r["phase"] for r in rows})
    head = "| gait phase (fraction of the step after heel strike) | " + " | ".join(
        f"{d} push recovered [N s]" for d in dirs) + " |"
    lines = [head, "|---|" + "---|" * len(dirs)]
    for ph in phases:
        cells = []
        for d in dirs:
            r = next((x for x in rows if x["phase"] == ph and x["direction"] == d), None)
            if r is None:
                cells.append("")
            else:
                cells.append((">= " if r["lower_bound"] else "") + f"{r['max_recovered_Ns']:.1f}")
        lines.append(f"| {ph:.3f} | " + " | ".join(cells) + " |")
    res = rows[0]["resolution_Ns"] if rows else 0
    lines.append("")
    lines.append(f"Bisection to {res:g} N s; push of {rows[0]['duration_s'] if rows else 0:g} s on the HAT centre of "
                 "mass; success = no fall and steps 3-5 after the push within 10 % of the plan.")
    return "\n".join(lines)


def _variants_table(study: dict) -> str:
    head = ("| variant | success | steps | slip / step [mm] | max sliding speed [mm/s] | cone edge [%] | "
            "force mismatch median [N] (/ m g) | mean step error [%] | hip height [m] | max pitch [deg] | "
            "impacts / step | failed checks |")
    lines = [head, "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in study["rows"]:
        z = r["hat_height_range_m"]
        err = r.get("step_length_error_rel")
        lines.append(
            f"| {r['label']} | {'yes' if r['success'] else 'no'} | {r['steps']} | {1e3 * r['max_slip_per_step_m']:.2f} | "
            f"{1e3 * r['max_sliding_speed_mps']:.1f} | {100 * r['cone_edge_fraction']:.2f} | "
            f"{r['force_mismatch_median_N']:.1f} ({r['force_mismatch_median_rel']:.3f}) | "
            f"{'' if err is None else f'{100 * err:.2f}'} | {z[0]:.3f}..{z[1]:.3f} | {r['hat_pitch_max_deg']:.2f} | "
            f"{r['impacts_per_step']:.2f} | {'; '.join(r['checks_failed']) or '-'} |")
    return "\n".join(lines)


def study_table(study: dict) -> str:
    """The markdown table of a study record (``metrics["study"]``)."""
    return _push_table(study) if study["kind"] == "push" else _variants_table(study)
