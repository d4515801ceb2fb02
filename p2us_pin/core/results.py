"""Results of a scenario run: what is written to a results folder and read back.

Folder layout (``results/<scenario>-<timestamp>/``):

* ``metrics.json`` — ``{"scenario", "seed", "controllers": {label: metrics}, "paper_comparison": [rows],
  "sweep": {...} (uncertainty studies), "runs": {label: {"file", "meta", "wall_s", "failure"}},
  "plan": {...}}``;
* ``config.toml`` — the resolved configuration (every default and seed written out);
* ``timeseries_<label>.npz`` or ``.csv`` — one per controller (arrays of :class:`SimulationLog`);
* ``path.png``, ``error.png``, ``forces.png`` (+ ``sweep.png``), ``scene.html``, ``report.md``.

:func:`load_results` returns the same :class:`Results` object that :func:`p2us_pin.run` returned.
"""

from __future__ import annotations

import csv
import json
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import ConfigError
from .simulate import SimulationLog

#: arrays of a SimulationLog written per controller (2-D ones get one CSV column per component)
LOG_ARRAYS = ("t", "q", "v", "qa", "va", "tau", "disturbance", "residual", "x", "kinetic", "potential", "spring",
              "x_ref", "qa_ref")


@dataclass
class Results:
    """One scenario run: metrics, time series per controller, the resolved config and the folder."""

    config: dict
    metrics: dict
    logs: dict[str, SimulationLog]
    out: Path | None = None
    table: str = ""
    files: list[str] = field(default_factory=list)
    #: the nominal Robot and the scene/plot extras (reference path, obstacles) of a run made in this
    #: process (None / {} after load_results)
    robot: object = field(default=None, repr=False, compare=False)
    extras: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def scenario(self) -> str:
        return self.metrics.get("scenario", "")

    @property
    def controllers(self) -> dict[str, dict]:
        """Metrics per controller label (rms, itae, iase, itase, std, max, rms_force, ...)."""
        return self.metrics.get("controllers", {})

    @property
    def paper_comparison(self) -> list[dict]:
        return self.metrics.get("paper_comparison", [])

    @property
    def failures(self) -> dict[str, str]:
        """``{label: message}`` of runs that diverged (their logs are partial)."""
        return {k: r["failure"] for k, r in self.metrics.get("runs", {}).items() if r.get("failure")}

    def __repr__(self) -> str:
        return (f"Results(scenario={self.scenario!r}, controllers={list(self.logs)}, "
                f"out={str(self.out) if self.out else None!r})")


def safe_label(label: str) -> str:
    """A file-name-safe version of a controller label."""
    return re.sub(r"[^A-Za-z0-9_.\-]+", "_", label).strip("_") or "controller"


def jsonable(obj):
    """JSON-ready copy: numpy scalars/arrays to Python, NaN to null, +-inf to "inf"/"-inf", paths to str."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.floating,)):
        obj = float(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, float) and not np.isfinite(obj):
        return None if np.isnan(obj) else ("inf" if obj > 0 else "-inf")
    if isinstance(obj, Path):
        return str(obj)
    return obj


def write_json(path: Path, data: dict) -> None:
    path.write_text(json.dumps(jsonable(data), indent=2) + "\n")


# ---------------------------------------------------------------------------------------------
def _log_arrays(log: SimulationLog) -> dict[str, np.ndarray]:
    out = {}
    for k in LOG_ARRAYS:
        a = getattr(log, k, None)
        if a is not None:
            out[k] = np.asarray(a, float)
    return out


def write_timeseries(out: Path, label: str, log: SimulationLog, fmt: str = "npz") -> Path:
    """Write one controller's log as ``timeseries_<label>.npz`` (arrays by name) or ``.csv``
    (one column per component: ``t, q_0.., v_0.., qa_0.., ...``)."""
    arrays = _log_arrays(log)
    stem = f"timeseries_{safe_label(label)}"
    if fmt == "npz":
        path = out / f"{stem}.npz"
        np.savez_compressed(path, **arrays)
        return path
    path = out / f"{stem}.csv"
    n = len(arrays["t"])
    cols, header = [], []
    for k, a in arrays.items():
        a = a.reshape(n, -1) if a.ndim > 1 or k not in ("t", "residual", "kinetic", "potential", "spring") else a.reshape(n, 1)
        if k in ("t", "residual", "kinetic", "potential", "spring"):
            header.append(k)
        else:
            header += [f"{k}_{j}" for j in range(a.shape[1])]
        cols.append(a)
    table = np.hstack(cols) if cols else np.zeros((n, 0))
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for row in table:
            w.writerow([repr(float(x)) for x in row])
    return path


def read_timeseries(path: Path, meta: dict | None = None) -> SimulationLog:
    """Inverse of :func:`write_timeseries`."""
    if path.suffix == ".npz":
        with np.load(path) as z:
            arrays = {k: z[k] for k in z.files}
    else:
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
        header, data = rows[0], np.array(rows[1:], float).reshape(len(rows) - 1, len(rows[0]))
        groups: dict[str, list[int]] = {}
        for j, h in enumerate(header):
            m = re.fullmatch(r"(.+)_(\d+)", h)
            key = m.group(1) if m and m.group(1) in LOG_ARRAYS else h
            groups.setdefault(key, []).append(j)
        arrays = {}
        for k, idx in groups.items():
            arrays[k] = data[:, idx[0]] if k in ("t", "residual", "kinetic", "potential", "spring") else data[:, idx]
    n = len(arrays["t"])
    get = lambda k, shape=(n, 0): arrays.get(k, np.zeros(shape))  # noqa: E731
    meta = dict(meta or {})
    return SimulationLog(
        t=arrays["t"], q=get("q"), v=get("v"), qa=get("qa"), va=get("va"), tau=get("tau"),
        disturbance=get("disturbance"), residual=get("residual", (n,)), x=get("x"),
        kinetic=get("kinetic", (n,)), potential=get("potential", (n,)), spring=get("spring", (n,)),
        x_ref=arrays.get("x_ref"), qa_ref=arrays.get("qa_ref"), wall_s=float(meta.get("wall_s", 0.0)),
        meta=meta.get("meta", {}),
    )


def load_results(directory: str | Path) -> Results:
    """Read a results folder written by :func:`p2us_pin.run` back into a :class:`Results`."""
    d = Path(directory)
    mpath = d / "metrics.json"
    if not mpath.is_file():
        raise ConfigError(f"{d}: not a results folder (no metrics.json); run `p2us-pin run CONFIG --out {d}` first")
    metrics = json.loads(mpath.read_text())
    cpath = d / "config.toml"
    config = tomllib.loads(cpath.read_text()) if cpath.is_file() else {}
    logs = {}
    for label, run in metrics.get("runs", {}).items():
        f = d / run["file"]
        if not f.is_file():
            raise ConfigError(f"{d}: time series of '{label}' is missing ({run['file']})")
        logs[label] = read_timeseries(f, run)
    table = (d / "table.txt").read_text() if (d / "table.txt").is_file() else ""
    files = sorted(p.name for p in d.iterdir() if p.is_file())
    return Results(config=config, metrics=metrics, logs=logs, out=d, table=table, files=files)
