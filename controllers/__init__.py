"""Controllers of p2us-pin: pure numpy, no Pinocchio.

Every controller implements :class:`controllers.base.Controller`: ``reset()`` and
``__call__(t, state, terms, ref) -> tau_a``, where ``terms`` are the reduced dynamics (M, C, G, J)
that p2us_pin computes from the controller's own nominal model at the measured state.
"""

from .base import Controller
from .registry import CONTROLLERS, make_controller

__all__ = ["CONTROLLERS", "Controller", "make_controller"]
