"""Planar biped walker: Pinocchio models, direct-collocation gaits (IPOPT via CasADi), QP walking control.

Public entry points: :func:`optimize_gait` (gait NLP from a TOML config) and :func:`run_walk`
(closed-loop walking simulation).  Heavy modules are imported lazily.
"""
from __future__ import annotations


def optimize_gait(config_path, out=None) -> dict:
    from .gait_io import optimize_gait as _f
    return _f(config_path, out)


def run_walk(config_path, out=None) -> dict:
    from .walk import run_walk as _f
    return _f(config_path, out)


__all__ = ["optimize_gait", "run_walk"]
