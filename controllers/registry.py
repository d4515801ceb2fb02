"""Registry of controllers: names (case-insensitive) -> classes.

Controller modules register their classes with :func:`register`; the bundled ones are imported by
``p2us_pin.controllers`` (this package). A family's own controllers register the same way.
"""

from __future__ import annotations

from .base import Controller

CONTROLLERS: dict[str, type[Controller]] = {}


def register(cls: type[Controller] | None = None, *, name: str | None = None):
    """Class decorator: ``@register`` (under ``cls.name``) or ``@register(name="...")``."""

    def deco(c: type[Controller]) -> type[Controller]:
        key = str(name or c.name)
        prev = CONTROLLERS.get(key)
        if prev is not None and prev is not c and (prev.__module__, prev.__qualname__) != (c.__module__, c.__qualname__):
            raise ValueError(f"controller name '{key}' is already registered by {prev.__module__}.{prev.__qualname__}")
        CONTROLLERS[key] = c
        return c

    return deco(cls) if cls is not None else deco


def lookup(name: str) -> type[Controller] | None:
    """The class registered under ``name`` (case-insensitive), or None."""
    by_lower = {k.lower(): v for k, v in CONTROLLERS.items()}
    return by_lower.get(str(name).lower())


def make_controller(name: str, gains: dict | None, na: int) -> Controller:
    """Instantiate the controller ``name`` with ``gains`` (defaults: the class's ``GAINS``).

    Raises ValueError for an unknown name, an unknown gain or a bad value.
    """
    cls = lookup(name)
    if cls is None:
        raise ValueError(f"unknown controller '{name}'; available: {', '.join(CONTROLLERS)}")
    return cls(gains or {}, na)
