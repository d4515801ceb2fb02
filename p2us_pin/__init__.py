"""p2us-pin: closed-loop robots from URDF, Pinocchio constrained dynamics, controllers and studies."""

from .errors import P2usError
from .robot import ReducedTerms, Robot, load_robot

__all__ = ["P2usError", "ReducedTerms", "Robot", "load_robot"]
__version__ = "0.1.0"

from .simulate import JointSpring, Reference, SimulationLog, State, simulate  # noqa: E402

__all__ += ["JointSpring", "Reference", "SimulationLog", "State", "simulate"]

from .results import Results, load_results  # noqa: E402
from .runner import run  # noqa: E402

__all__ += ["Results", "load_results", "run"]
