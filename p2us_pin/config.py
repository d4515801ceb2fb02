"""Scenario configuration: TOML files validated into typed models (pydantic v2).

A scenario file has the tables ``[scenario]``, ``[robot]``, ``[[controllers]]`` (one or more),
``[reference]`` (with ``[reference.hsa]``), ``[disturbance]``, ``[simulation]``, optional
``[study]`` and ``[outputs]``; ``docs/configs.md`` documents every key. Units are SI (m, s, N, rad).

Every problem is reported as one :class:`~p2us_pin.errors.ConfigError` line that names the file,
the key path (``controllers[1].gains.lam``), the bad value and what is allowed; an unknown key gets
a did-you-mean suggestion. A URDF path is resolved relative to the config file.
"""

from __future__ import annotations

import difflib
import math
import os
import tomllib
from pathlib import Path
from typing import Any, Literal, Union, get_args, get_origin

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from .errors import ConfigError

Vec3 = list[float]


class _Strict(BaseModel):
    """Base of every table: unknown keys are errors; values are type-checked without coercion of
    strings into numbers."""

    model_config = ConfigDict(extra="forbid", validate_assignment=False)


class ScenarioSection(_Strict):
    """``[scenario]``: identity of the run."""

    name: str = Field(pattern=r"^[A-Za-z0-9_.\-]+$", description="folder-safe name (results/<name>-<timestamp>)")
    description: str = ""
    seed: int = Field(default=0, ge=0, description="master seed, recorded in the outputs")
    kind: Literal["tracking", "walker_walk"] = "tracking"


class RobotSection(_Strict):
    """``[robot]``: the nominal model (the controllers' model) and how the simulated plant differs."""

    urdf: str = "p2us"
    uncertainty: float = Field(default=0.0, ge=0.0, lt=1.0,
                               description="plant masses/inertias x U[1-X, 1+X] per body")
    uncertainty_seed: int = Field(default=0, ge=0)
    plant_scale: dict[str, float] = Field(default_factory=dict,
                                          description="deterministic plant mass/inertia factors per link or joint")

    @field_validator("plant_scale")
    @classmethod
    def _positive(cls, v: dict[str, float]) -> dict[str, float]:
        for k, f in v.items():
            if not (f > 0 and math.isfinite(f)):
                raise ValueError(f"factor of '{k}' must be a positive number, got {f}")
        return v


class ControllerSection(_Strict):
    """``[[controllers]]``: one controller of the comparison (registry name + gains)."""

    name: str
    label: str | None = None
    gains: dict[str, Union[float, list[float]]] = Field(default_factory=dict)

    @property
    def display(self) -> str:
        return self.label or self.name


class Obstacle(_Strict):
    """A circular (2-D planning) or spherical (3-D) obstacle."""

    center: Vec3 = Field(min_length=3, max_length=3)
    radius: float = Field(gt=0.0)


class HSASection(_Strict):
    """``[reference.hsa]``: Harmony Search parameters."""

    hms: int = Field(default=30, ge=2, description="harmony memory size")
    hmcr: float = Field(default=0.9, ge=0.0, le=1.0, description="harmony memory considering rate")
    par: float = Field(default=0.3, ge=0.0, le=1.0, description="pitch adjusting rate")
    bandwidth: float = Field(default=0.01, gt=0.0, description="pitch adjustment bandwidth [m]")
    bandwidth_min: float | None = Field(default=None, gt=0.0,
                                        description="final bandwidth of a geometric decay [m] (None: constant)")
    iterations: int = Field(default=3000, ge=1)
    seed: int | None = Field(default=None, ge=0, description="HSA seed (None: the scenario's master seed)")

    @model_validator(mode="after")
    def _bw(self) -> "HSASection":
        if self.bandwidth_min is not None and self.bandwidth_min > self.bandwidth:
            raise ValueError(f"bandwidth_min = {self.bandwidth_min} must not exceed bandwidth = {self.bandwidth}")
        return self


class ReferenceSection(_Strict):
    """``[reference]``: the task-space reference, planned (``hsa``) or explicit (``spline``)."""

    kind: Literal["hsa", "spline", "file"] = "hsa"
    start: Vec3 | None = Field(default=None, min_length=3, max_length=3)
    goal: Vec3 | None = Field(default=None, min_length=3, max_length=3)
    duration: float = Field(default=10.0, gt=0.0)
    dims: Literal[2, 3] = 2
    n_points: int = Field(default=3, ge=1, le=20)
    margin: float = Field(default=0.01, ge=0.0)
    alpha: float = Field(default=1.0, ge=0.0)
    beta: float = Field(default=1.0, ge=0.0)
    obstacles: list[Obstacle] = Field(default_factory=list)
    n_samples: int = Field(default=200, ge=10, description="spline samples of the length/collision terms")
    n_check: int = Field(default=2001, ge=10, description="samples of the final feasibility check")
    cond_max: float = Field(default=50.0, gt=1.0, description="max condition number of dIK/dx on the path")
    box_pad: float = Field(default=0.03, ge=0.0, description="m, search box padding around start/goal/obstacles")
    hsa: HSASection = Field(default_factory=HSASection)
    points: list[Vec3] | None = None
    times: list[float] | None = None
    file: str | None = Field(default=None, description="CSV the spline points came from (kind = \"file\")")

    @model_validator(mode="after")
    def _complete(self) -> "ReferenceSection":
        if self.kind == "hsa":
            for key in ("start", "goal"):
                if getattr(self, key) is None:
                    raise ValueError(f"'{key}' is required when kind = \"hsa\"")
        else:
            if self.points is None or len(self.points) < 2:
                raise ValueError("kind = \"spline\" needs 'points' (at least 2 of [x, y, z], start .. goal)")
            for i, p in enumerate(self.points):
                if len(p) != 3:
                    raise ValueError(f"points[{i}] must have 3 coordinates, got {len(p)}")
            if self.times is None:
                n = len(self.points)
                self.times = [self.duration * i / (n - 1) for i in range(n)]
            if len(self.times) != len(self.points):
                raise ValueError(f"'times' has {len(self.times)} entries but 'points' has {len(self.points)}")
            if self.times[0] != 0.0 or any(b <= a for a, b in zip(self.times, self.times[1:])):
                raise ValueError(f"'times' must start at 0 and increase strictly, got {self.times}")
            if abs(self.times[-1] - self.duration) > 1e-12:
                raise ValueError(f"times[-1] = {self.times[-1]} must equal duration = {self.duration}")
            self.start, self.goal = list(self.points[0]), list(self.points[-1])
        return self


class DisturbanceSection(_Strict):
    """``[disturbance]``: extra actuator forces, tau_d,i = A_i sin(omega_i t + phase_i)."""

    kind: Literal["none", "sinusoidal"] = "none"
    amplitude: list[float] = Field(default_factory=list)
    omega: list[float] = Field(default_factory=list)
    phase: list[float] = Field(default_factory=list)

    @model_validator(mode="after")
    def _lengths(self) -> "DisturbanceSection":
        if self.kind == "sinusoidal":
            if not self.amplitude or not self.omega:
                raise ValueError("kind = \"sinusoidal\" needs 'amplitude' and 'omega' (one per actuator)")
            if not self.phase:
                self.phase = [0.0] * len(self.amplitude)
            n = {len(self.amplitude), len(self.omega), len(self.phase)}
            if len(n) != 1:
                raise ValueError(f"amplitude, omega and phase must have the same length, got "
                                 f"{len(self.amplitude)}, {len(self.omega)}, {len(self.phase)}")
        return self


class SimulationSection(_Strict):
    """``[simulation]``: plant step, controller period (zero-order hold) and integrator."""

    duration: float = Field(default=10.0, gt=0.0, le=3600.0)
    dt: float = Field(default=1e-3, gt=0.0, le=0.1)
    control_dt: float | None = Field(default=None, gt=0.0)
    integrator: Literal["rk4", "semi_implicit"] = "rk4"

    @model_validator(mode="after")
    def _multiple(self) -> "SimulationSection":
        if self.control_dt is None:
            self.control_dt = self.dt
        r = self.control_dt / self.dt
        if abs(r - round(r)) > 1e-9 or round(r) < 1:
            raise ValueError(f"control_dt = {self.control_dt} must be a positive multiple of dt = {self.dt}")
        if self.dt > self.duration:
            raise ValueError(f"dt = {self.dt} is longer than duration = {self.duration}")
        return self


class StudySection(_Strict):
    """``[study]``: repeat the comparison over uncertainty levels and seeds."""

    kind: Literal["uncertainty_sweep"] = "uncertainty_sweep"
    levels: list[float] = Field(min_length=1)
    seeds: list[int] = Field(default_factory=lambda: [0], min_length=1)

    @field_validator("levels")
    @classmethod
    def _levels(cls, v: list[float]) -> list[float]:
        for x in v:
            if not 0.0 <= x < 1.0:
                raise ValueError(f"uncertainty level {x} outside [0, 1)")
        return v


class OutputsSection(_Strict):
    """``[outputs]``: where results go and what is written."""

    dir: str = "results"
    timeseries: Literal["npz", "csv"] = "npz"
    plots: bool = True
    scene: bool = True
    report: bool = True
    scene_fps: int = Field(default=25, ge=5, le=60)


class ScenarioConfig(_Strict):
    """A whole scenario file."""

    scenario: ScenarioSection
    robot: RobotSection = Field(default_factory=RobotSection)
    controllers: list[ControllerSection] = Field(min_length=1)
    reference: ReferenceSection
    disturbance: DisturbanceSection = Field(default_factory=DisturbanceSection)
    simulation: SimulationSection = Field(default_factory=SimulationSection)
    study: StudySection | None = None
    outputs: OutputsSection = Field(default_factory=OutputsSection)
    #: file the config was read from (None for a dict); not part of the TOML
    source: str | None = Field(default=None, exclude=True)

    @model_validator(mode="after")
    def _labels(self) -> "ScenarioConfig":
        seen: dict[str, int] = {}
        for i, c in enumerate(self.controllers):
            if c.display in seen:
                raise ValueError(f"controllers[{i}]: label '{c.display}' already used by controllers[{seen[c.display]}];"
                                 " give one of them a distinct 'label'")
            seen[c.display] = i
        return self

    def to_dict(self) -> dict:
        """The resolved configuration (every default filled in), TOML-ready."""
        return _drop_none(self.model_dump(mode="python"))


# ---------------------------------------------------------------------------------------------
# loading and error reporting
# ---------------------------------------------------------------------------------------------
def _did_you_mean(word: str, options) -> str:
    close = difflib.get_close_matches(str(word), [str(o) for o in options], n=1, cutoff=0.5)
    return f"; did you mean '{close[0]}'?" if close else ""


def _fmt_path(loc) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "<top level>"


def _model_of(annotation):
    """The BaseModel class inside an annotation (Model, list[Model], Model | None), if any."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation, False
    origin = get_origin(annotation)
    if origin is list:
        inner = get_args(annotation)[0]
        m, _ = _model_of(inner)
        return m, True if m is not None else False
    if origin is Union or str(origin) == "types.UnionType" or origin is not None:
        for a in get_args(annotation):
            m, is_list = _model_of(a)
            if m is not None:
                return m, is_list
    return None, False


def _check_keys(model: type[BaseModel], raw: Any, loc: tuple) -> None:
    """Reject unknown keys recursively with a did-you-mean suggestion."""
    if not isinstance(raw, dict):
        return
    fields = {k: f for k, f in model.model_fields.items() if not (f.exclude is True)}
    for key, val in raw.items():
        if key not in fields:
            allowed = ", ".join(fields)
            raise ConfigError(f"{_fmt_path(loc + (key,))}: unknown key{_did_you_mean(key, fields)} "
                              f"(allowed in {_fmt_path(loc) if loc else 'the top level'}: {allowed})")
        sub, is_list = _model_of(fields[key].annotation)
        if sub is None:
            continue
        if is_list and isinstance(val, list):
            for i, item in enumerate(val):
                _check_keys(sub, item, loc + (key, i))
        elif not is_list:
            _check_keys(sub, val, loc + (key,))


def _short(value: Any, n: int = 60) -> str:
    s = repr(value)
    return s if len(s) <= n else s[: n - 3] + "..."


def _validation_message(exc: ValidationError) -> str:
    err = exc.errors(include_url=False)[0]
    loc = tuple(p for p in err["loc"] if not (isinstance(p, str) and p.startswith("function-")))
    path = _fmt_path(loc)
    msg = err["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    if err["type"] == "missing":
        return f"{path}: required key is missing"
    inp = err.get("input")
    if isinstance(inp, dict) and err["type"].startswith("value_error"):
        return f"{path}: {msg}"
    return f"{path} = {_short(inp)}: {msg}"


def _resolve_urdf(urdf: str, base: Path | None) -> str:
    from .urdf_io import BUNDLED, ERD_PREFIX

    if urdf in BUNDLED or urdf.startswith(ERD_PREFIX):
        return urdf
    p = Path(urdf).expanduser()
    if not p.is_absolute() and base is not None:
        p = base / p
    if not p.is_file():
        raise ConfigError(f"robot.urdf = {urdf!r}: file not found (looked for {p}); use a path relative to the "
                          f"config file, a bundled name ({', '.join(BUNDLED)}) or {ERD_PREFIX}NAME")
    return str(p.resolve())


def read_samples(path: Path) -> tuple[list[list[float]], list[float]]:
    """(points, times) from a CSV of rows ``t, x, y, z`` (s, m); an optional header line is skipped."""
    import numpy as np

    try:
        lines = [ln for ln in path.read_text().splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    except OSError as exc:
        raise ConfigError(f"reference.file = {str(path)!r}: cannot read it ({exc.strerror})") from None
    try:
        float(lines[0].split(",")[0])
    except (ValueError, IndexError):
        lines = lines[1:]
    try:
        A = np.array([[float(v) for v in ln.split(",")] for ln in lines], float)
    except ValueError as exc:
        raise ConfigError(f"reference.file = {str(path)!r}: not a CSV of numbers t, x, y, z ({exc})") from None
    if A.ndim != 2 or A.shape[1] != 4 or len(A) < 2:
        raise ConfigError(f"reference.file = {str(path)!r}: need at least 2 rows of 4 columns t, x, y, z; "
                          f"got shape {A.shape}")
    return A[:, 1:].tolist(), (A[:, 0] - A[0, 0]).tolist()


def _expand_file_reference(raw: dict, base: Path | None) -> dict:
    """``[reference] kind = "file"``: read the CSV (relative to the config file) into an explicit
    spline; the resolved config keeps the points, the times and the file's absolute path."""
    ref = raw.get("reference")
    if not (isinstance(ref, dict) and ref.get("kind") == "file"):
        return raw
    ref = dict(ref)
    if "file" not in ref:
        raise ConfigError("reference.file: required when kind = \"file\" (a CSV of t, x, y, z rows)")
    for key in ("points", "times"):
        if key in ref:
            raise ConfigError(f"reference.{key}: not allowed with kind = \"file\" (the file gives them)")
    p = Path(str(ref["file"])).expanduser()
    if not p.is_absolute() and base is not None:
        p = base / p
    if not p.is_file():
        raise ConfigError(f"reference.file = {ref['file']!r}: file not found (looked for {p})")
    points, times = read_samples(p)
    ref.update(kind="spline", points=points, times=times, file=str(p.resolve()))
    ref.setdefault("duration", times[-1])
    return {**raw, "reference": ref}


def _check_controllers(cfg: ScenarioConfig) -> None:
    """Controller names against the registry, gain names against each class's ``GAINS``."""
    try:
        from controllers.registry import CONTROLLERS
    except ImportError as exc:
        raise ConfigError(f"controllers: the controller registry (controllers/registry.py) is not available: {exc}")
    by_lower = {k.lower(): k for k in CONTROLLERS}
    for i, c in enumerate(cfg.controllers):
        key = by_lower.get(c.name.lower())
        if key is None:
            raise ConfigError(f"controllers[{i}].name = {c.name!r}: unknown controller{_did_you_mean(c.name, CONTROLLERS)} "
                              f"(allowed: {', '.join(CONTROLLERS)})")
        allowed = getattr(CONTROLLERS[key], "GAINS", None)
        if allowed is None:
            continue
        for g, val in c.gains.items():
            if g not in allowed:
                raise ConfigError(f"controllers[{i}].gains.{g} = {_short(val)}: unknown gain for {key}"
                                  f"{_did_you_mean(g, allowed)} (allowed: {', '.join(allowed) or 'none'})")


def validate_config(raw: dict, source: str | os.PathLike | None = None, check_controllers: bool = True) -> ScenarioConfig:
    """Validate a parsed TOML dict. ``source`` (the file) anchors relative URDF paths.

    Raises :class:`ConfigError` with ``<file>: <key path> = <value>: <problem>``.
    """
    prefix = f"{Path(source).name}: " if source is not None else ""
    try:
        if not isinstance(raw, dict):
            raise ConfigError(f"a scenario must be a table of tables, got {type(raw).__name__}")
        _check_keys(ScenarioConfig, raw, ())
        raw = _expand_file_reference(raw, Path(source).resolve().parent if source is not None else None)
        try:
            cfg = ScenarioConfig.model_validate(raw, strict=False)
        except ValidationError as exc:
            raise ConfigError(_validation_message(exc)) from None
        base = Path(source).resolve().parent if source is not None else None
        cfg.robot.urdf = _resolve_urdf(cfg.robot.urdf, base)
        cfg.source = None if source is None else str(Path(source).resolve())
        if cfg.reference.hsa.seed is None:  # record the seed actually used
            cfg.reference.hsa.seed = cfg.scenario.seed
        if check_controllers:
            _check_controllers(cfg)
    except ConfigError as exc:
        if prefix and not str(exc).startswith(prefix):
            raise ConfigError(prefix + str(exc)) from None
        raise
    return cfg


def read_toml(path: str | os.PathLike) -> dict:
    """Parse a TOML file; syntax errors become one-line ConfigErrors with line and column."""
    p = Path(path)
    if not p.is_file():
        hint = ""
        if not p.suffix and bundled_config_path(str(path)) is not None:
            hint = f" (a bundled config of that name exists: {bundled_config_path(str(path))})"
        raise ConfigError(f"config file not found: {path}{hint}")
    try:
        with open(p, "rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p.name}: TOML syntax error: {exc}") from None


def scenario_kind(raw: dict) -> str:
    """``[scenario].kind`` of a parsed file ("tracking" when absent)."""
    sc = raw.get("scenario", {}) if isinstance(raw, dict) else {}
    return str(sc.get("kind", "tracking")) if isinstance(sc, dict) else "tracking"


def load_config(path: str | os.PathLike, check_controllers: bool = True) -> ScenarioConfig:
    """Read and validate a scenario file (or a bundled config name such as ``p2us_maneuver1``)."""
    p = Path(path)
    if not p.is_file() and bundled_config_path(str(path)) is not None:
        p = bundled_config_path(str(path))
    return validate_config(read_toml(p), source=p, check_controllers=check_controllers)


# ---------------------------------------------------------------------------------------------
# bundled configs
# ---------------------------------------------------------------------------------------------
DEFAULT_CONFIG = "p2us_maneuver1"


def bundled_configs_dir() -> Path:
    """The installed package data ``p2us_pin/bundled_configs/``, or ``configs/`` of a source checkout."""
    pkg = Path(__file__).resolve().parent / "bundled_configs"
    if pkg.is_dir() and any(pkg.glob("*.toml")):
        return pkg
    return Path(__file__).resolve().parents[1] / "configs"


def bundled_config_path(name: str) -> Path | None:
    """Path of the bundled config ``name`` (with or without ``.toml``), or None."""
    stem = name[:-5] if name.endswith(".toml") else name
    if os.sep in stem or "/" in stem:
        return None
    p = bundled_configs_dir() / f"{stem}.toml"
    return p if p.is_file() else None


def list_bundled_configs() -> list[str]:
    return sorted(p.stem for p in bundled_configs_dir().glob("*.toml"))


# ---------------------------------------------------------------------------------------------
# TOML writer (the stdlib reads TOML but does not write it)
# ---------------------------------------------------------------------------------------------
def _drop_none(obj):
    if isinstance(obj, dict):
        return {k: _drop_none(v) for k, v in obj.items() if v is not None}
    if isinstance(obj, list):
        return [_drop_none(v) for v in obj]
    return obj


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + " }"
    if hasattr(v, "tolist"):
        return _toml_value(v.tolist())
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _toml_key(k: str) -> str:
    import re

    return k if re.fullmatch(r"[A-Za-z0-9_\-]+", k) else _toml_value(str(k))


def _is_table(v) -> bool:
    return isinstance(v, dict)


def _is_table_array(v) -> bool:
    return isinstance(v, list) and len(v) > 0 and all(isinstance(x, dict) for x in v)


def _emit(lines: list[str], prefix: str, table: dict) -> None:
    scalars = [(k, v) for k, v in table.items() if not _is_table(v) and not _is_table_array(v)]
    subs = [(k, v) for k, v in table.items() if _is_table(v)]
    arrays = [(k, v) for k, v in table.items() if _is_table_array(v)]
    for k, v in scalars:
        lines.append(f"{_toml_key(k)} = {_toml_value(v)}")
    for k, v in subs:
        name = f"{prefix}.{_toml_key(k)}" if prefix else _toml_key(k)
        inline_ok = not any(_is_table(x) or _is_table_array(x) for x in v.values())
        if not v:
            lines.append("")
            lines.append(f"[{name}]")
            continue
        lines.append("")
        lines.append(f"[{name}]")
        if inline_ok:
            for kk, vv in v.items():
                lines.append(f"{_toml_key(kk)} = {_toml_value(vv)}")
        else:
            _emit(lines, name, v)
    for k, v in arrays:
        name = f"{prefix}.{_toml_key(k)}" if prefix else _toml_key(k)
        for item in v:
            lines.append("")
            lines.append(f"[[{name}]]")
            _emit(lines, name, item)


def dumps_toml(data: dict, header: str = "") -> str:
    """Serialise nested dicts/lists of str, int, float, bool to TOML (tables of tables,
    arrays of tables); round-trips through :func:`tomllib.loads`."""
    lines: list[str] = [f"# {h}" for h in header.splitlines()] if header else []
    _emit(lines, "", data)
    return "\n".join(lines).lstrip("\n") + "\n"
