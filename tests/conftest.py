"""Shared fixtures. Importing :mod:`p2us_pin.api` registers the bundled families (scenario kinds,
reference planners, comparison sources), as the command line does."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

import p2us_pin.api  # noqa: F401  (registration of the bundled families)

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def root() -> Path:
    """The repository root (configs/, urdf/)."""
    return ROOT


@pytest.fixture(scope="session")
def p2us_robot():
    """The bundled physical P2US model (read-only use: tests must not mutate it)."""
    import p2us_pin as pp

    return pp.load_robot("p2us")


def stewart_generator() -> dict:
    """The generator's Stewart parameters (tools/generate_urdf.py), read independently of the URDF."""
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        from generate_urdf import STEWART
    finally:
        sys.path.pop(0)
    return STEWART


def stewart_joint_points(g: dict) -> tuple[np.ndarray, np.ndarray]:
    """(B, P): base joint points (world) and platform joint points (platform frame), (6, 3) each, from
    the generator's circle radii and pair spacings."""
    B, P = [], []
    for i in range(6):
        pair, sgn = divmod(i, 2)
        sgn = 1 if sgn else -1
        ab = 2 * math.pi * pair / 3 + sgn * g["half_b"]
        ap = 2 * math.pi * pair / 3 + sgn * (math.pi / 3 - g["half_p"])
        B.append(g["Rb"] * np.array([math.cos(ab), math.sin(ab), 0.0]))
        P.append(g["Rp"] * np.array([math.cos(ap), math.sin(ap), 0.0]))
    return np.array(B), np.array(P)


@pytest.fixture(scope="session")
def walker_plan():
    """The bundled walker gait (configs/walker_gait.toml) solved once: (summary, trajectory)."""
    from p2us_pin.families.walker.optimize import load_gait_config, solve_gait

    summary, tr, _ = solve_gait(load_gait_config(ROOT / "configs" / "walker_gait.toml"))
    assert summary["success"], summary["status"]
    return summary, tr


@pytest.fixture(scope="session")
def walker_walk20(walker_plan):
    """A 20-step closed-loop walk of the bundled gait with the default walk settings (walker_walk.toml)."""
    from p2us_pin.families.walker.models import walker_robot
    from p2us_pin.families.walker.walk import WalkSettings, simulate_walk

    _, tr = walker_plan
    return tr, simulate_walk(tr, walker_robot(), walker_robot(), WalkSettings(steps=20))
