"""Scenario kinds of the walker family: ``walker_gait`` (a gait NLP) and ``walker_walk`` (the
QP-controlled walk of a planned gait on the core contact plant).

File models: :mod:`p2us_pin.families.walker.config`. Each kind prepares its run specs (picklable, the
gait trajectory embedded as lists), runs a spec in a pure function of it (building its own robots), and
writes the results folder.
"""

from __future__ import annotations

from pathlib import Path

from ...core import registry
from ...core.config.base import resolve_path
from ...core.kinds import Prepared, ScenarioKind
from ...core.pipeline import RunSpec
from ...core.results import Results, jsonable
from .config import GaitFile, WalkFile, check_gait


class WalkerGaitKind(ScenarioKind):
    name = "walker_gait"
    family = "walker"
    description = "direct-collocation gait of a planar biped (Kelly's benchmark or walker.urdf), IPOPT"
    config_model = GaitFile

    def check(self, cfg) -> None:
        check_gait(cfg)

    def prepare(self, cfg, progress: bool = False) -> Prepared:
        return Prepared([RunSpec(self.name, "gait", cfg.to_dict(), {}, self.plugins(cfg), 0)])

    def run(self, spec: RunSpec, progress: bool = False) -> dict:
        from .optimize import solve_gait

        cfg = check_gait(GaitFile.model_validate(spec.config))
        summary, tr, w = solve_gait(cfg)
        failure = None if summary["success"] else f"the gait NLP did not converge: {summary['status']}"
        return {"label": spec.label, "metrics": summary, "log": {"trajectory": tr, "w": w}, "failure": failure}

    def finish(self, cfg, prepared, records) -> Results:
        rec = records[0]
        metrics = dict(rec["metrics"])
        metrics["runs"] = {"gait": {"failure": rec["failure"], "wall_s": rec.get("wall_s")}}
        return Results(config=cfg.to_dict(), metrics=metrics, logs={}, extras={"gait": rec["log"]})

    def write(self, results, cfg, out: Path, progress: bool = False) -> Path:
        from ...core.outputs import write_config
        from .optimize import write_gait_outputs

        g = results.extras["gait"]
        summary = {k: v for k, v in results.metrics.items() if k not in ("runs", "wall_s")}
        write_gait_outputs(out, cfg, summary, g["trajectory"], g["w"])
        write_config(Path(out), cfg)
        return Path(out)


class WalkerWalkKind(ScenarioKind):
    name = "walker_walk"
    family = "walker"
    description = "QP-controlled walk of an optimised gait on the core contact plant"
    config_model = WalkFile

    def resolve(self, cfg, base):
        from ...core.config.bundled import bundled_config_path

        if cfg.walk.trajectory:
            cfg.walk.trajectory = resolve_path(cfg.walk.trajectory, base, "walk.trajectory")
            return cfg
        g = cfg.walk.gait_config  # a path relative to this file, or a bundled config name
        bp = bundled_config_path(g)
        if bp is not None and not (base is not None and (base / g).is_file()):
            cfg.walk.gait_config = str(bp)
        else:
            cfg.walk.gait_config = resolve_path(g, base, "walk.gait_config")
        return cfg

    def prepare(self, cfg, progress: bool = False) -> Prepared:
        from . import walk_run
        from .trajectory_io import trajectory_to_lists

        tr, gait_files = walk_run.gait_trajectory(cfg)
        run = {"trajectory": trajectory_to_lists(tr)}
        return Prepared([RunSpec(self.name, "walk", cfg.to_dict(), run, self.plugins(cfg), 0)],
                        {"gait_files": gait_files})

    def run(self, spec: RunSpec, progress: bool = False) -> dict:
        from . import walk_run
        from .trajectory_io import trajectory_from_lists

        cfg = WalkFile.model_validate(spec.config)
        metrics, log = walk_run.walk_from_config(cfg, trajectory_from_lists(spec.run["trajectory"]))
        return {"label": spec.label, "metrics": metrics, "log": log, "failure": metrics.get("failure")}

    def finish(self, cfg, prepared, records) -> Results:
        rec = records[0]
        metrics = dict(rec["metrics"])
        metrics["runs"] = {"walk": {"failure": rec["failure"], "wall_s": rec.get("wall_s")}}
        return Results(config=cfg.to_dict(), metrics=jsonable(metrics), logs={}, table="",
                       extras={"walk_log": rec["log"], "gait_files": prepared.context.get("gait_files", {})})

    def write(self, results, cfg, out: Path, progress: bool = False) -> Path:
        from ...core.outputs import write_config
        from .walk_run import write_walk_outputs

        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        write_config(out, cfg)
        write_walk_outputs(out, cfg, results.metrics, results.extras.get("walk_log"), results.extras.get("gait_files"))
        return out


registry.register_kind(WalkerGaitKind())
registry.register_kind(WalkerWalkKind())
