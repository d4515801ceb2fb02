"""Shared pieces of the bad-input tests (test_validation.py, test_validation_properties.py): small
valid inputs to break, and the in-process command-line call that checks the error contract."""

from __future__ import annotations

import contextlib
import io
import json
import math
import warnings
from pathlib import Path

from p2us_pin.cli import main

#: a small, valid tracking scenario (0.05 s, no plots or scene): the mutation base
SCENARIO = {
    "scenario": {"name": "v", "seed": 1},
    "robot": {"urdf": "p2us", "uncertainty": 0.1, "uncertainty_seed": 2},
    "controllers": [{"name": "PD", "gains": {"kp": 400.0, "kd": 40.0}}, {"name": "FL"}],
    "reference": {"kind": "spline", "points": [[-0.03, -0.02, -0.30], [0.0, 0.0, -0.30], [0.03, 0.02, -0.30]],
                  "duration": 0.05, "margin": 0.005, "obstacles": [{"center": [0.06, -0.06, -0.30], "radius": 0.01}]},
    "disturbance": {"kind": "sinusoidal", "amplitude": [1.0, 1.0, 1.0], "omega": [10.0, 10.0, 10.0],
                    "phase": [0.0, 0.0, 0.0]},
    "simulation": {"duration": 0.05, "dt": 0.001, "control_dt": 0.002},
    "outputs": {"plots": False, "scene": False, "report": False, "timeseries": "npz"},
}

INERTIAL = ('<inertial><origin xyz="0 0 0"/><mass value="0.5"/>'
            '<inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>')


def urdf_text(body: str, name: str = "tiny") -> str:
    return f'<?xml version="1.0"?>\n<robot name="{name}">\n<link name="world"/>\n{body}\n</robot>\n'


def transmission(joint: str, name: str | None = None) -> str:
    return (f'<transmission name="{name or joint + "_t"}"><type>transmission_interface/SimpleTransmission</type>'
            f'<joint name="{joint}"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>'
            "</joint></transmission>")


def arm(inertial_a: str = INERTIAL, inertial_b: str = INERTIAL, axis_b: str = "0 0 1",
        limit_b: str = 'lower="-3" upper="3"', extra: str = "") -> str:
    """A slider 'ja' (link a) and a hinge 'jb' (link b, on a) on the world: a 2-DOF serial arm."""
    return f"""<link name="a">{inertial_a}</link>
<link name="b">{inertial_b}</link>
<joint name="ja" type="prismatic"><parent link="world"/><child link="a"/><axis xyz="1 0 0"/>
  <limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
<joint name="jb" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0 0.2 0"/><axis xyz="{axis_b}"/>
  <limit {limit_b} effort="10" velocity="1"/></joint>
{extra}"""


def planar_biped(with_contacts: bool = True) -> str:
    """A planar floating base (x, z prismatic + pitch: no URDF planar joint) with two hip-driven legs:
    mobility 5, two actuators; the feet's <contact>s make the under-actuation legal."""
    leg = lambda s, y: f"""<link name="leg_{s}">{INERTIAL}</link>
<joint name="hip_{s}" type="revolute"><parent link="trunk"/><child link="leg_{s}"/><origin xyz="0 {y} -0.1"/>
  <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="50" velocity="5"/></joint>"""  # noqa: E731
    contacts = "".join(f'<contact name="foot_{s}" link="leg_{s}" plane="xz"><origin xyz="0 0 -0.5"/></contact>'
                       for s in "lr") if with_contacts else ""
    return f"""<link name="px"/><link name="pz"/><link name="trunk">{INERTIAL}</link>
<joint name="base_x" type="prismatic"><parent link="world"/><child link="px"/><axis xyz="1 0 0"/>
  <limit lower="-10" upper="10" effort="0" velocity="10"/></joint>
<joint name="base_z" type="prismatic"><parent link="px"/><child link="pz"/><axis xyz="0 0 1"/>
  <limit lower="-2" upper="2" effort="0" velocity="10"/></joint>
<joint name="base_pitch" type="revolute"><parent link="pz"/><child link="trunk"/><axis xyz="0 1 0"/>
  <limit lower="-3" upper="3" effort="0" velocity="10"/></joint>
{leg("l", 0.1)}
{leg("r", -0.1)}
{transmission("hip_l")}{transmission("hip_r")}
{contacts}"""


def wheeled_pendulum(with_rolling: bool = True) -> str:
    """A differential-drive base (x, y, yaw chain) with two driven wheels and a passive pole:
    mobility 3 under the rolling constraints (nv 6, rank 3), two actuators."""
    wheel = lambda s, y: f"""<link name="wheel_{s}">{INERTIAL}</link>
<joint name="wheel_{s}_joint" type="revolute"><parent link="body"/><child link="wheel_{s}"/><origin xyz="0 {y} 0"/>
  <axis xyz="0 1 0"/><limit lower="-1e6" upper="1e6" effort="5" velocity="50"/></joint>"""  # noqa: E731
    rolling = ('<rolling name="roll_l" wheel="wheel_l_joint" radius="0.05"/>'
               '<rolling name="roll_r" wheel="wheel_r_joint" radius="0.05"/>') if with_rolling else ""
    return f"""<link name="bx"/><link name="by"/><link name="body">{INERTIAL}</link><link name="pole">{INERTIAL}</link>
<joint name="base_x" type="prismatic"><parent link="world"/><child link="bx"/><origin xyz="0 0 0.05"/><axis xyz="1 0 0"/>
  <limit lower="-100" upper="100" effort="0" velocity="10"/></joint>
<joint name="base_y" type="prismatic"><parent link="bx"/><child link="by"/><axis xyz="0 1 0"/>
  <limit lower="-100" upper="100" effort="0" velocity="10"/></joint>
<joint name="base_yaw" type="revolute"><parent link="by"/><child link="body"/><axis xyz="0 0 1"/>
  <limit lower="-100" upper="100" effort="0" velocity="10"/></joint>
{wheel("l", 0.2)}
{wheel("r", -0.2)}
<joint name="pole_joint" type="revolute"><parent link="body"/><child link="pole"/><origin xyz="0 0 0.3"/>
  <axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5" effort="0" velocity="10"/></joint>
{transmission("wheel_l_joint")}{transmission("wheel_r_joint")}
{rolling}"""


FREE_BODY = """<joint name="free" type="floating"><parent link="world"/><child link="body"/></joint>
<link name="body"><inertial><origin xyz="0 0 0"/><mass value="1.0"/>
<inertia ixx="1.0" ixy="0" ixz="0" iyy="2.0" iyz="0" izz="3.0"/></inertial></link>"""


def call(argv: list[str]) -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of ``p2us-pin ARGV`` run in this process."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")  # what a terminal shows (pytest would capture it otherwise) ...
        for quiet in (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning):
            warnings.simplefilter("ignore", quiet)  # ... less what Python hides by default
        try:
            rc = main(argv)
        except SystemExit as exc:  # argparse
            rc = exc.code if isinstance(exc.code, int) else 2
    shown = "".join(f"{x.category.__name__}: {x.message}\n" for x in w)
    return rc, out.getvalue(), shown + err.getvalue()


def assert_one_line_error(rc: int, err: str, code: int = 2) -> str:
    """The error contract: exit ``code``, exactly one error line on stderr (after any one-line
    ``warning: ...`` notes printed before the failure, e.g. gains too stiff for the control period),
    no traceback; returns the error line."""
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("warning: ")]
    assert rc == code, f"exit {rc}, stderr: {err[-2000:]}"
    assert "Traceback" not in err, err[-2000:]
    assert len(lines) == 1, err[-2000:]
    prefix = "error: " if code == 2 else "internal error: "
    assert lines[0].startswith(prefix), lines[0]
    return lines[0]


def nonfinite(obj, path: str = "") -> list[str]:
    """Key paths of values that stand for non-finite numbers in a metrics.json (null, "inf", NaN)."""
    if isinstance(obj, dict):
        return [p for k, v in obj.items() for p in nonfinite(v, f"{path}.{k}")]
    if isinstance(obj, list):
        return [p for i, v in enumerate(obj) for p in nonfinite(v, f"{path}[{i}]")]
    if obj is None or obj in ("inf", "-inf") or (isinstance(obj, float) and not math.isfinite(obj)):
        return [path]
    return []


def assert_contract(rc: int, err: str, out_dir: Path) -> None:
    """Either a valid run (exit 0, every controller metric finite; stderr empty or one-line
    ``warning: ...`` notes, e.g. gains too stiff for the control period) or exit 2 with one line."""
    if rc == 0:
        assert all(line.startswith("warning: ") for line in err.strip().splitlines()), err[-2000:]
        metrics = json.loads((out_dir / "metrics.json").read_text())
        bad = nonfinite(metrics.get("controllers", {}))
        assert not bad, f"exit 0 with non-finite metrics {bad[:5]}"
    else:
        assert_one_line_error(rc, err)
