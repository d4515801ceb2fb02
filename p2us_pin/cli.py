"""The ``p2us-pin`` command line. Every command is one call of the Python API.

Exit codes: 0 success, 2 bad input (one-line message on stderr, no traceback), 1 internal failure.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from .errors import P2usError


def _info(args) -> int:
    from .robot import load_robot, workspace_check

    robot = load_robot(args.urdf)
    summary = robot_summary(robot, samples=args.samples)
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(f"robot        {summary['name']}  ({summary['urdf']})")
    print(f"nq / nv / na {summary['nq']} / {summary['nv']} / {summary['na']}   (mobility {summary['mobility']})")
    print(f"loops        {summary['loops']} ({summary['constraint_rows']} constraint rows)")
    print(f"actuated     {', '.join(summary['actuated'])}")
    print(f"task frame   {summary['task_frame']} ({summary['task_type']})")
    print(f"total mass   {summary['mass_kg']:.4g} kg")
    print(f"home task    {np.round(summary['home_task'], 5).tolist()}")
    ws = summary.get("workspace")
    if ws:
        print(f"workspace    {ws['reachable']}/{ws['samples']} sampled actuations assemble; task-space box "
              f"min {np.round(ws['min'], 4).tolist()} max {np.round(ws['max'], 4).tolist()}")
    return 0


def robot_summary(robot, samples: int = 200, seed: int = 0) -> dict:
    """Model summary: sizes, loops, actuation, mass and a sampled workspace (seeded)."""
    out = {
        "name": robot.name,
        "urdf": str(robot.desc.path),
        "nq": robot.nq,
        "nv": robot.nv,
        "na": robot.na,
        "mobility": robot.nv - robot.nc,
        "loops": len(robot.loops),
        "constraint_rows": robot.nc,
        "actuated": robot.actuated_joints,
        "task_frame": robot.task_link,
        "task_type": robot.task_type,
        "mass_kg": robot.mass,
        "home_task": robot.task_position(robot.q_home).tolist(),
    }
    if samples > 0:
        rng = np.random.default_rng(seed)
        lo, hi = robot.qa_lower.copy(), robot.qa_upper.copy()
        bad = ~np.isfinite(lo) | ~np.isfinite(hi) | (hi <= lo)
        lo[bad], hi[bad] = -np.pi, np.pi
        X, ok = [], 0
        for _ in range(samples):
            qa = rng.uniform(lo, hi)
            try:
                q = robot.forward_kinematics(qa)
            except P2usError:
                continue
            ok += 1
            X.append(robot.task_position(q))
        if X:
            X = np.array(X)
            out["workspace"] = {"samples": samples, "reachable": ok, "seed": seed,
                                "min": X.min(axis=0).tolist(), "max": X.max(axis=0).tolist()}
    return out


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="p2us-pin", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    pi = sub.add_parser("info", help="print a model summary of a URDF (path or bundled name)")
    pi.add_argument("urdf")
    pi.add_argument("--samples", type=int, default=200, help="random actuations for the workspace sample")
    pi.add_argument("--json", action="store_true")
    pi.set_defaults(func=_info)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except P2usError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
