"""Scenario kinds of the walker family: ``walker_walk`` (the QP-controlled walk of a planned gait).

The file model is a pydantic model on the core's config base (unknown keys get the shared
did-you-mean errors); the run is :func:`p2us_pin.families.walker.walk.run_walk`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field

from ...core import registry
from ...core.config.base import Strict, resolve_path
from ...core.config.sections import ScenarioFile, ScenarioSection
from ...core.kinds import Prepared, ScenarioKind
from ...core.pipeline import RunSpec
from ...core.results import Results


class WalkScenario(ScenarioSection):
    kind: Literal["walker_walk"] = "walker_walk"


class WalkSection(Strict):
    gait_config: str = Field(default="walker_gait", description="gait config solved first (path or bundled name)")
    trajectory: str = Field(default="", description="an existing trajectory.npz of optimize-gait ('' = solve)")
    steps: int = Field(default=20, ge=1, le=1000)
    mu: float = Field(default=0.6, ge=0.05, le=2.0)
    dt: float = Field(default=1e-3, ge=1e-5, le=1e-2)


class ControlSection(Strict):
    kp: float = Field(default=400.0, ge=0.0)
    kd: float = Field(default=40.0, ge=0.0)
    w_pitch: float = Field(default=10.0, ge=0.0)


class PushSection(Strict):
    after_steps: int = Field(default=5, ge=1)
    duration_s: float = Field(default=0.1, ge=1e-3, le=1.0)
    max_impulse_Ns: float = Field(default=0.0, ge=0.0)
    bisection_iters: int = Field(default=5, ge=0, le=20)


class WalkOutputs(Strict):
    dir: str = "results"
    plots: bool = True
    scene: bool = True
    scene_fps: int = Field(default=25, ge=5, le=25)


class WalkFile(ScenarioFile):
    scenario: WalkScenario
    walk: WalkSection = Field(default_factory=WalkSection)
    control: ControlSection = Field(default_factory=ControlSection)
    push: PushSection = Field(default_factory=PushSection)
    outputs: WalkOutputs = Field(default_factory=WalkOutputs)


class WalkerWalkKind(ScenarioKind):
    name = "walker_walk"
    family = "walker"
    description = "QP-controlled walk of an optimised gait on the contact plant"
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
        return Prepared([RunSpec(self.name, "walk", cfg.to_dict(), {}, self.plugins(cfg), 0)])

    def run(self, spec: RunSpec, progress: bool = False) -> dict:
        from .walk import walk_from_config

        cfg = WalkFile.model_validate(spec.config)
        metrics, log = walk_from_config(cfg)
        return {"label": spec.label, "metrics": metrics, "log": log, "failure": None}

    def finish(self, cfg, prepared, records) -> Results:
        rec = records[0]
        return Results(config=cfg.to_dict(), metrics=rec["metrics"], logs={}, table="",
                       extras={"walk_log": rec["log"]})

    def write(self, results, cfg, out: Path, progress: bool = False) -> Path:
        from ...core.outputs import write_config
        from .walk import write_walk_outputs

        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        write_config(out, cfg)
        write_walk_outputs(out, cfg, results.metrics, results.extras.get("walk_log"))
        return out


registry.register_kind(WalkerWalkKind())
