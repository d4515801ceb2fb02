"""Shared fixtures. Importing :mod:`p2us_pin.api` registers the bundled families (scenario kinds,
reference planners, comparison sources), as the command line does."""

from __future__ import annotations

from pathlib import Path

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
