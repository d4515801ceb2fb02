"""p2us-pin: constrained robots from URDF, Pinocchio dynamics, controllers, studies and scenes.

The public API (names resolved on first use, so ``import p2us_pin.controllers`` stays light):

* models: :func:`load_robot`, :class:`Robot`, :class:`ReducedTerms`, :class:`FullTerms`;
* simulation: :func:`simulate`, :class:`State`, :class:`Reference`, :class:`SimulationLog`,
  :class:`JointSpring`;
* scenarios: :func:`run`, :func:`run_one`, :func:`load_results`, :class:`Results`, :func:`tune`,
  :func:`load_config`, :func:`list_registered`;
* errors: :class:`P2usError` and its subclasses (:class:`ConfigError`, :class:`SimulationDiverged`, ...).
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_LAZY = {
    "load_robot": "p2us_pin.core.loading",
    "Robot": "p2us_pin.core.robot",
    "ReducedTerms": "p2us_pin.core.terms",
    "FullTerms": "p2us_pin.core.terms",
    "simulate": "p2us_pin.core.simulate",
    "State": "p2us_pin.core.simulate",
    "Reference": "p2us_pin.core.simulate",
    "SimulationLog": "p2us_pin.core.simulate",
    "JointSpring": "p2us_pin.core.simulate",
    "Results": "p2us_pin.core.results",
    "load_results": "p2us_pin.core.results",
    "run": "p2us_pin.api",
    "run_one": "p2us_pin.api",
    "tune": "p2us_pin.api",
    "load_config": "p2us_pin.api",
    "list_registered": "p2us_pin.api",
    "RunSpec": "p2us_pin.api",
}
_ERRORS = ("P2usError", "URDFError", "LoopError", "ActuationError", "InertiaError", "AssemblyError",
           "UnreachableError", "SingularityError", "ConfigError", "FileError", "SimulationDiverged", "QPSolveError",
           "DesignError")
for _e in _ERRORS:
    _LAZY[_e] = "p2us_pin.core.errors"

__all__ = sorted(_LAZY)


def _map_source_controllers() -> None:
    """Installed (or editable-installed), the controllers are the subpackage ``p2us_pin.controllers``.
    In a bare source checkout they are the top-level folder ``controllers/``: map the package name
    to it (a meta-path finder for that one name), so code run from a checkout imports the same module."""
    import importlib.abc
    import importlib.util
    import sys
    from pathlib import Path

    here = Path(__file__).resolve().parent
    src = here.parent / "controllers" / "__init__.py"
    if (here / "controllers" / "__init__.py").is_file() or not src.is_file():
        return

    class _SourceControllers(importlib.abc.MetaPathFinder):
        def find_spec(self, fullname, path=None, target=None):
            if fullname != "p2us_pin.controllers":
                return None
            return importlib.util.spec_from_file_location(fullname, src, submodule_search_locations=[str(src.parent)])

    sys.meta_path.append(_SourceControllers())


_map_source_controllers()


def __getattr__(name: str):
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module 'p2us_pin' has no attribute '{name}'")
    val = getattr(importlib.import_module(mod), name)
    globals()[name] = val
    return val


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
