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
