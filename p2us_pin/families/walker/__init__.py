"""Planar biped walker family: Pinocchio models, direct-collocation gaits (IPOPT via CasADi), QP walking.

Registers, on import, the family and its scenario kind ``walker_walk``. Public entry points:
:func:`optimize_gait` (gait NLP from a TOML config) and :func:`run_walk` (closed-loop walk).
Heavy modules are imported lazily.
"""
from __future__ import annotations

from ...core import registry
from . import kinds  # noqa: F401  (registration)

registry.register_family("walker", "planar biped walker: collocation gaits and QP walking", __name__)


def optimize_gait(config_path, out=None) -> dict:
    from .gait_io import optimize_gait as _f
    return _f(config_path, out)


def run_walk(config_path, out=None):
    """Run a ``walker_walk`` scenario file (the core pipeline); returns its :class:`Results`."""
    from ...core.config.loader import load_config
    from ...core.pipeline import execute

    return execute(load_config(config_path), out)


__all__ = ["optimize_gait", "run_walk"]
