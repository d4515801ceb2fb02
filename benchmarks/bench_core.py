"""Core cost figures of p2us-pin: reduced dynamics terms and one simulation step.

Prints one JSON object per line (medians over many calls, microseconds, this machine):

* ``reduced_terms``: ``Robot.reduced_terms(q, v)`` (M_r, C_r, G_r, J, Jdot, S, Sdot) at random
  consistent states (seed 0), median over ``--batches`` batches of ``--calls`` calls;
* ``constraint_dynamics``: ``Robot.forward_dynamics`` (pin.constraintDynamics) on the same states,
  for scale;
* ``simulate_step``: ``pp.simulate`` RK4 (4 constrained-dynamics evaluations + projection on the
  loop manifold), no controller, 2 s at dt = 1 ms, the mechanism held by gravity-balancing springs on
  its actuated joints (as in tests/test_foundation_simulation.py); ``wall_s / steps``, median of
  ``--runs`` runs.

Run: ``PYTHONPATH=. python benchmarks/bench_core.py [--robots p2us stewart]``.
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np

import p2us_pin as pp

SETUPS = {
    # mid-workspace task pose, spring stiffness [N/m], initial actuated velocity [m/s]
    "p2us": (np.array([0.01, -0.01, -0.30]), 300.0, 0.05 * np.array([1.0, -0.5, 0.3])),
    "p2us_lumped": (np.array([0.01, -0.01, -0.30]), 300.0, 0.05 * np.array([1.0, -0.5, 0.3])),
    "stewart": (np.array([0.01, -0.01, 1.80, 0.01, 0.02, -0.01]), 2e5,
                0.02 * np.array([1.0, -0.5, 0.3, 0.7, -0.2, 0.4])),
}


def _states(robot, x0, n, rng):
    hw = 0.02 * np.ones(robot.nx)
    out = []
    for _ in range(n):
        qa = robot.inverse_kinematics(x0 + rng.uniform(-1, 1, robot.nx) * hw)
        q = robot.assemble(qa)
        out.append((q, robot.velocity_from_actuated(q, rng.normal(size=robot.na) * 0.1)))
    return out


def _per_call(fn, states, calls, batches):
    meds = []
    for b in range(batches):
        q, v = states[b % len(states)]
        fn(q, v)  # warm
        t0 = time.perf_counter()
        for _ in range(calls):
            fn(q, v)
        meds.append((time.perf_counter() - t0) / calls)
    return 1e6 * float(np.median(meds))


def bench(name, calls, batches, runs, duration):
    robot = pp.load_robot(name)
    x0, k, va = SETUPS[name]
    rng = np.random.default_rng(0)
    states = _states(robot, x0, 10, rng)
    tau0 = np.zeros(robot.na)
    common = {"robot": name, "nq": robot.nq, "nv": robot.nv, "na": robot.na, "constraint_rows": robot.nc,
              "python": platform.python_version()}
    us = _per_call(lambda q, v: robot.reduced_terms(q, v), states, calls, batches)
    print(json.dumps({**common, "what": "reduced_terms", "us_per_call": us, "calls": calls * batches}), flush=True)
    us = _per_call(lambda q, v: robot.forward_dynamics(q, v, tau0), states, calls, batches)
    print(json.dumps({**common, "what": "constraint_dynamics", "us_per_call": us, "calls": calls * batches}), flush=True)
    qa = robot.inverse_kinematics(x0)
    q0 = robot.assemble(qa)
    G = robot.reduced_terms(q0, np.zeros(robot.nv)).G
    spring = pp.JointSpring(np.full(robot.na, k), qa + G / k)
    v0 = robot.velocity_from_actuated(q0, va)
    per_step, res, drift = [], 0.0, 0.0
    for _ in range(runs):
        log = pp.simulate(robot, None, duration, 1e-3, q0, v0, spring=spring)
        per_step.append(log.wall_s / log.meta["steps"])
        res = float(log.residual.max())
        drift = float(np.abs(log.energy - log.energy[0]).max() / log.kinetic.max())
    print(json.dumps({**common, "what": "simulate_step", "integrator": "rk4", "dt": 1e-3, "duration_s": duration,
                      "us_per_step": 1e6 * float(np.median(per_step)), "runs": runs,
                      "max_loop_residual_m": res, "energy_drift": drift}), flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", nargs="+", default=["p2us", "stewart"], choices=sorted(SETUPS))
    ap.add_argument("--calls", type=int, default=200, help="calls per timed batch")
    ap.add_argument("--batches", type=int, default=15, help="timed batches (median)")
    ap.add_argument("--runs", type=int, default=3, help="simulation runs (median)")
    ap.add_argument("--duration", type=float, default=2.0, help="simulated time per run [s]")
    a = ap.parse_args(argv)
    for name in a.robots:
        bench(name, a.calls, a.batches, a.runs, a.duration)


if __name__ == "__main__":
    main()
