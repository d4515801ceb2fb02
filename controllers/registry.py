"""Registry of the bundled controllers: names (case-insensitive) -> classes."""

from __future__ import annotations

from .abs import AdaptiveBacksteppingSM
from .base import Controller
from .fl import FeedbackLinearization
from .pid import PD, PID
from .sliding_mode import SlidingMode

CONTROLLERS: dict[str, type[Controller]] = {
    "FL": FeedbackLinearization,
    "SM": SlidingMode,
    "ABS": AdaptiveBacksteppingSM,
    "PD": PD,
    "PID": PID,
}


def make_controller(name: str, gains: dict | None, na: int) -> Controller:
    """Instantiate the controller ``name`` with ``gains`` (defaults: the class's ``GAINS``).

    Raises ValueError for an unknown name, an unknown gain or a bad value.
    """
    cls = CONTROLLERS.get(str(name).upper())
    if cls is None:
        raise ValueError(f"unknown controller '{name}'; available: {', '.join(CONTROLLERS)}")
    return cls(gains or {}, na)
