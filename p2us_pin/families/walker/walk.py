"""Closed-loop walking: the optimised gait tracked by the QP controller on the core contact plant.

Two model instances: the plant robot (stepped by :class:`~p2us_pin.core.contact_plant.ContactPlant`,
which resolves its own contact impulses) and the controller's nominal robot, whose
:meth:`~p2us_pin.core.robot.Robot.full_terms` (M, h, every contact's Jacobian, drift and position) feed
the registered controller ``walker_qp`` (:class:`p2us_pin.controllers.walker_qp.WalkerQP`, pure numpy)
at the measured state. Per tick of ``dt``:

1. the phase of the current step (left/right by relabel) gives the reference and the planned contacts;
2. the controller's contact set is the planned contacts in touch (sensed: f_z > 1 N in the last plant
   step), its QP gives the joint torques;
3. an optional horizontal push on the HAT centre of mass (a generalized force ``J^T F`` from the plant
   model) is added, and the plant steps;
4. :class:`~p2us_pin.families.walker.walk_metrics.WalkRecorder` records touchdowns, slip, cone use.

A QP that does not solve (plant or controller) ends the walk with a ``failure`` naming the tick, the
time and proxsuite's status; what was computed until then is kept.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ...controllers.walker_qp import ContactReference, QPFailed, WalkerQP
from ...core.contact_plant import ContactPlant
from ...core.errors import QPSolveError
from .models import FEET, POINTS, plane_position
from .reference import GaitReference
from .walk_metrics import WalkRecorder, fell


@dataclass
class MeasuredState:
    """What the controller is given at a tick: time, (q, v) and the contacts sensed in touch."""

    t: float
    q: np.ndarray
    v: np.ndarray
    in_touch: tuple = ()


@dataclass
class WalkSettings:
    """The walk's numbers: plant friction ``mu`` and step ``dt`` [s]; controller gains ``kp`` [1/s^2],
    ``kd`` [1/s], ``w_pitch`` (task weight of the HAT pitch), ``mu_ctrl`` (the controller's friction
    coefficient, default 0.9 mu)."""

    steps: int = 20
    mu: float = 0.6
    dt: float = 1e-3
    kp: float = 400.0
    kd: float = 40.0
    w_pitch: float = 10.0
    mu_ctrl: float | None = None
    extra: dict = field(default_factory=dict)

    @property
    def controller_mu(self) -> float:
        return 0.9 * self.mu if self.mu_ctrl is None else self.mu_ctrl


def make_controller(robot, s: WalkSettings) -> WalkerQP:
    """The registered ``walker_qp`` controller for the walker (unactuated base x, z: weight 0; pitch: w_pitch)."""
    nbase = robot.nv - robot.na
    w_base = np.zeros(nbase)
    w_base[-1] = s.w_pitch
    return WalkerQP({"kp": s.kp, "kd": s.kd, "mu": s.controller_mu}, robot.na, tau_max=robot.effort_limit,
                    w_base=w_base, bodies=FEET)


def initial_state(tr, robot) -> tuple[np.ndarray, np.ndarray]:
    """The plan's first (q, v), lowered so that the stance foot touches the ground."""
    q = tr[0]["q"][:, 0].copy()
    v = tr[0]["v"][:, 0].copy()
    q[1] -= min(plane_position(robot, q, "heel_r")[1], plane_position(robot, q, "toe_r")[1])
    return q, v


def simulate_walk(tr, plant_robot, ctrl_robot, s: WalkSettings, push=None, t_max=None, record=False) -> dict:
    """Closed-loop walk of the plan ``tr``. ``push`` = (after touchdown n, impulse [N s], duration [s]):
    a horizontal force impulse / duration on the HAT centre of mass from the n-th touchdown on.

    Returns the metrics (:class:`WalkRecorder` plus timing, ``fell``, ``failure``) and, with ``record``,
    ``_log`` (t, q, tau, forces every 5 ticks and the last state) and ``_touchdowns``."""
    plant = ContactPlant(plant_robot, mu=s.mu, dt=s.dt)
    ctrl = make_controller(ctrl_robot, s)
    ref = GaitReference(tr, ctrl_robot)
    B = plant_robot.B
    q, v = initial_state(tr, plant_robot)
    dt = s.dt
    t, t_step0, left = 0.0, 0.0, False
    sensed = ("heel_r", "toe_r")
    T_end = t_max if t_max is not None else (s.steps + 1.5) * ref.T
    rec = WalkRecorder(s.mu)
    ticks_us, qp_us, solve_us, plant_us = [], [], [], []
    retries = {"plant": 0, "controller": 0}
    log, push_t, failure, nticks, is_fallen = [], None, None, 0, False
    tau = np.zeros(plant_robot.na)
    forces = {p: np.zeros(2) for p in POINTS}
    wall0 = time.perf_counter()
    while t < T_end:
        tau_ph = t - t_step0
        if tau_ph >= ref.T:
            t_step0 += ref.T
            tau_ph -= ref.T
            left = not left
        _, q_r, v_r, a_r, _, f_r = ref.at(tau_ph, left)
        planned = ref.planned(tau_ph, left)
        tc = time.perf_counter()
        terms = ctrl_robot.full_terms(q, v, POINTS)
        try:
            tau = ctrl(t, MeasuredState(t, q, v, sensed), terms, ContactReference(q_r, v_r, a_r, planned, f_r))
        except QPFailed as exc:
            failure = f"walker_qp: the controller's QP failed at tick {nticks} (t = {t:.4f} s): status {exc.status}"
            break
        ticks_us.append((time.perf_counter() - tc) * 1e6)
        qp_us.append(ctrl.last["tick_us"])
        solve_us.append(ctrl.last["solve_us"])
        retries["controller"] += int(ctrl.last["retried"])
        f_ext = 0.0
        if push is not None and rec.n_steps >= push[0]:
            if push_t is None:
                push_t = t
            if t - push_t < push[2]:
                f_ext = plant_robot.point_force(q, "hat", np.array([push[1] / push[2], 0.0, 0.0]))
        tp = time.perf_counter()
        try:
            q, v, step = plant.step(q, v, B @ tau + f_ext, tick=nticks, t=t)
        except QPSolveError as exc:
            failure = str(exc)
            break
        plant_us.append((time.perf_counter() - tp) * 1e6)
        retries["plant"] += int(step.retried)
        t += dt
        nticks += 1
        forces = step.forces
        sensed = tuple(p for p in POINTS if forces[p][1] > 1.0)
        rec.update(t, step)
        if record and nticks % 5 == 0:
            log.append((t, q.copy(), tau.copy(), {p: f.copy() for p, f in forces.items()}))
        if fell(q):
            is_fallen = True
            break
        if rec.n_steps >= s.steps and t_max is None:
            break
    wall = time.perf_counter() - wall0
    if record and (not log or log[-1][0] != t):
        log.append((t, q.copy(), tau.copy(), {p: f.copy() for p, f in forces.items()}))
    res = rec.metrics(ref.L)
    res.update({
        "fell": bool(is_fallen), "failure": failure, "sim_time_s": t, "wall_s": wall,
        "real_time_factor": t / wall if wall > 0 else None,
        "qp_tick_us_median": float(np.median(qp_us)) if qp_us else None,
        "qp_tick_us_p95": float(np.percentile(qp_us, 95)) if qp_us else None,
        "controller_tick_us_median": float(np.median(ticks_us)) if ticks_us else None,
        "qp_solve_us_median": float(np.median(solve_us)) if solve_us else None,
        "plant_step_us_median": float(np.median(plant_us)) if plant_us else None,
        "qp_cold_restarts": retries,
        "ticks": nticks,
    })
    if record:
        res["_log"] = log
        res["_touchdowns"] = rec.touchdowns
    return res
