"""Generate the bundled closed-loop URDFs (urdf/p2us.urdf, urdf/p2us_lumped.urdf, urdf/stewart.urdf).

The URDFs in ``urdf/`` are committed; this script documents how every number in them was obtained
and regenerates them: ``python tools/generate_urdf.py``.

Conventions (see docs/urdf_extensions.md): loop closures are ``<loop>`` elements, actuation is the
standard ``<transmission>`` element, the task (end-effector) frame is ``<task_frame>``. Every frame of
a moving link is world-aligned at the home pose, so the neutral configuration of the tree *is* the
home pose of the mechanism (the loop closures hold there).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
G = 9.81


def _v(x) -> str:
    return " ".join(f"{float(c):.12g}" for c in x)


def _rpy_z_to(e: np.ndarray) -> np.ndarray:
    """Roll-pitch-yaw of a rotation taking the z axis onto the unit vector e."""
    e = e / np.linalg.norm(e)
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, e)
    s, c = np.linalg.norm(axis), float(z @ e)
    if s < 1e-12:
        R = np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    else:
        k = axis / s
        K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        ang = math.atan2(s, c)
        R = np.eye(3) + math.sin(ang) * K + (1 - math.cos(ang)) * K @ K
    # ZYX (URDF rpy) from R
    pitch = math.asin(-max(-1.0, min(1.0, R[2, 0])))
    roll = math.atan2(R[2, 1], R[2, 2])
    yaw = math.atan2(R[1, 0], R[0, 0])
    return np.array([roll, pitch, yaw])


def _inertial(mass: float, com, I: np.ndarray) -> str:
    return (
        f'    <inertial>\n      <origin xyz="{_v(com)}" rpy="0 0 0"/>\n      <mass value="{mass:.12g}"/>\n'
        f'      <inertia ixx="{I[0,0]:.12g}" ixy="{I[0,1]:.12g}" ixz="{I[0,2]:.12g}" '
        f'iyy="{I[1,1]:.12g}" iyz="{I[1,2]:.12g}" izz="{I[2,2]:.12g}"/>\n    </inertial>\n'
    )


def _rod_inertia(mass: float, length: float, radius: float, e: np.ndarray, dumbbell: bool) -> np.ndarray:
    """Inertia about the COM of a rod along unit vector e: uniform solid cylinder, or a dumbbell
    (two point masses m/2 at the ends, zero axial inertia)."""
    P = np.eye(3) - np.outer(e, e)
    if dumbbell:
        return mass * length**2 / 4.0 * P
    It = mass * (3 * radius**2 + length**2) / 12.0
    Ia = mass * radius**2 / 2.0
    return It * P + Ia * np.outer(e, e)


def _box_inertia(m, a, b, c):
    return np.diag([m * (b * b + c * c) / 12, m * (a * a + c * c) / 12, m * (a * a + b * b) / 12])


def _disc_inertia(m, r, h):
    return np.diag([m * (3 * r * r + h * h) / 12, m * (3 * r * r + h * h) / 12, m * r * r / 2])


def _visual(geom: str, xyz=(0, 0, 0), rpy=(0, 0, 0), color="0.6 0.6 0.6 1") -> str:
    return (
        f'    <visual>\n      <origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>\n      <geometry>{geom}</geometry>\n'
        f'      <material name="c{abs(hash(color)) % 10**6}"><color rgba="{color}"/></material>\n    </visual>\n'
    )


def _transmission(joint: str) -> str:
    return (
        f'  <transmission name="{joint}_transmission">\n'
        "    <type>transmission_interface/SimpleTransmission</type>\n"
        f'    <joint name="{joint}"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>\n'
        f'    <actuator name="{joint}_actuator"><mechanicalReduction>1</mechanicalReduction></actuator>\n'
        "  </transmission>\n"
    )


def _universal(parent: str, name: str, origin, a1, a2, cross_mass, cross_I, child: str) -> str:
    """A universal joint as two revolute joints through one point, with a small cross link."""
    I = np.eye(3) * cross_I
    s = f'  <joint name="{name}_u1" type="revolute">\n    <parent link="{parent}"/>\n    <child link="{name}_cross"/>\n'
    s += f'    <origin xyz="{_v(origin)}" rpy="0 0 0"/>\n    <axis xyz="{_v(a1)}"/>\n'
    s += '    <limit lower="-1.5" upper="1.5" effort="0" velocity="20"/>\n  </joint>\n'
    s += f'  <link name="{name}_cross">\n' + _inertial(cross_mass, (0, 0, 0), I)
    s += _visual('<sphere radius="0.006"/>', color="0.2 0.2 0.2 1") + "  </link>\n"
    s += f'  <joint name="{name}_u2" type="revolute">\n    <parent link="{name}_cross"/>\n    <child link="{child}"/>\n'
    s += f'    <origin xyz="0 0 0" rpy="0 0 0"/>\n    <axis xyz="{_v(a2)}"/>\n'
    s += '    <limit lower="-1.5" upper="1.5" effort="0" velocity="20"/>\n  </joint>\n'
    return s


# --------------------------------------------------------------------------------------------------
# 3-[P2(US)]: Mazare & Taghizadeh 2019, Table 1
# --------------------------------------------------------------------------------------------------
P2US = dict(
    R=0.325,  # base radius [m] (Table 1)
    r=0.028,  # platform radius [m] (Table 1)
    l=0.340,  # rod length [m] (Table 1)
    beta=math.radians(40.0),  # slider inclination (Table 1)
    m_e=0.5,  # platform mass [kg] (paper)
    m_p=0.5,  # slider (piston) mass [kg] (paper)
    m_l=0.2,  # mass of the two rods of one limb [kg] (paper)
    # --- not given by the paper (choices, documented in docs/robots.md) ---
    spacing=0.050,  # distance between the two rods of a parallelogram [m]
    rod_radius=0.005,  # rod radius [m] (uniform solid rod in the physical model)
    cross_mass=0.005,  # universal-joint cross [kg] (taken out of the slider's 0.5 kg)
    home_z=-0.30,  # home platform height [m] (the paper's plane of maneuver 1)
    q_min=-0.05,
    q_max=0.25,  # slider travel [m]
    f_max=200.0,  # actuator force limit [N]
)


def p2us_home_slider(p, home_z):
    """Closed-form IK of the sheet (only used to place the home pose of the generated file)."""
    out = []
    for i in range(3):
        a = 2 * math.pi * i / 3
        u = np.array([math.sin(a), -math.cos(a), 0.0])
        d = -math.cos(p["beta"]) * u - math.sin(p["beta"]) * np.array([0, 0, 1.0])
        w = np.array([0, 0, home_z]) + (p["r"] - p["R"]) * u
        wd = w @ d
        out.append(wd - math.sqrt(wd * wd - w @ w + p["l"] ** 2))
    return out


def make_p2us(lumped: bool) -> str:
    p = P2US
    name = "p2us_lumped" if lumped else "p2us"
    ez = np.array([0, 0, 1.0])
    home = np.array([0, 0, p["home_z"]])
    q_home = p2us_home_slider(p, p["home_z"])
    rod_m = p["m_l"] / 2
    if lumped:
        cross_m, cross_I = 0.0, 0.0  # massless crosses (a zero mass carries no rotational inertia)
        slider_m = p["m_p"]
    else:
        cross_m, cross_I = p["cross_mass"], 2e-7
        slider_m = p["m_p"] - 2 * p["cross_mass"]
    hdr = "lumped dynamic model of the paper (eq. 7)" if lumped else "physical model"
    s = f'<?xml version="1.0"?>\n<!-- 3-[P2(US)] translational parallel robot, {hdr}.\n'
    s += "     Geometry: Mazare & Taghizadeh 2019, Table 1 (R = 325 mm, r = 28 mm, l = 340 mm, beta = 40 deg).\n"
    s += "     Generated by tools/generate_urdf.py; loop closures in <loop>, actuation in <transmission>,\n"
    s += "     see docs/urdf_extensions.md. Every moving frame is world-aligned at the home pose\n"
    s += f"     (platform at z = {p['home_z']} m), so the neutral configuration of the tree closes every loop. -->\n"
    if lumped:
        s += "<!-- Lumped: each rod is a dumbbell (m_l/4 at each end, no axial inertia), so exactly m_p + m_l/2\n"
        s += "     moves with each slider and m_e + 3 m_l/2 with the platform, as in the paper's eq. 7. -->\n"
    s += f'<robot name="{name}">\n  <link name="world"/>\n'
    # platform
    Ip = _disc_inertia(p["m_e"], 0.045, 0.012)
    s += '  <joint name="platform_free" type="floating">\n    <parent link="world"/>\n    <child link="platform"/>\n'
    s += f'    <origin xyz="{_v(home)}" rpy="0 0 0"/>\n  </joint>\n'
    s += '  <link name="platform">\n' + _inertial(p["m_e"], (0, 0, 0), Ip)
    s += _visual('<cylinder radius="0.045" length="0.012"/>', color="0.85 0.45 0.1 1")
    s += "  </link>\n"
    loops = ""
    for i in range(3):
        k = i + 1
        a = 2 * math.pi * i / 3
        u = np.array([math.sin(a), -math.cos(a), 0.0])
        t = np.cross(ez, u)
        d = -math.cos(p["beta"]) * u - math.sin(p["beta"]) * ez
        A = p["R"] * u
        B_home = A + q_home[i] * d  # slider reference point at home
        # prismatic slider: joint frame world-aligned at A, axis d; q is the paper's q_i.
        s += f'  <joint name="slider{k}" type="prismatic">\n    <parent link="world"/>\n    <child link="slider{k}"/>\n'
        s += f'    <origin xyz="{_v(A)}" rpy="0 0 0"/>\n    <axis xyz="{_v(d)}"/>\n'
        s += f'    <limit lower="{p["q_min"]}" upper="{p["q_max"]}" effort="{p["f_max"]}" velocity="2"/>\n  </joint>\n'
        s += f'  <link name="slider{k}">\n' + _inertial(slider_m, (0, 0, 0), _box_inertia(slider_m, 0.07, 0.07, 0.03))
        s += _visual('<box size="0.07 0.07 0.03"/>', rpy=_rpy_z_to(-d) * 0, color="0.2 0.4 0.8 1")
        s += "  </link>\n"
        # guide rail (visual only, on the base)
        for side, sgn in (("a", 1.0), ("b", -1.0)):
            off = sgn * p["spacing"] / 2 * t
            Bp = B_home + off  # U centre at home
            Cp = home + p["r"] * u + off  # ball centre at home
            e = (Cp - Bp) / np.linalg.norm(Cp - Bp)
            assert abs(np.linalg.norm(Cp - Bp) - p["l"]) < 1e-9
            a1 = t
            a2 = np.cross(e, t)
            a2 /= np.linalg.norm(a2)
            rod = f"rod{k}{side}"
            s += _universal(f"slider{k}", rod, q_home[i] * d * 0 + off, a1, a2, cross_m, cross_I, rod)
            # note: the U centre is at `off` in the slider frame because the slider frame sits at
            # A + q d, i.e. the slider point B; the rod link frame sits at the U centre.
            Ir = _rod_inertia(rod_m, p["l"], p["rod_radius"], e, dumbbell=lumped)
            s += f'  <link name="{rod}">\n' + _inertial(rod_m, e * p["l"] / 2, Ir)
            s += _visual(f'<cylinder radius="{p["rod_radius"]}" length="{p["l"]}"/>', xyz=e * p["l"] / 2,
                         rpy=_rpy_z_to(e), color="0.75 0.75 0.75 1")
            s += _visual('<sphere radius="0.008"/>', xyz=e * p["l"], color="0.2 0.2 0.2 1")
            s += "  </link>\n"
            loops += f'  <loop name="limb{k}{side}" type="ball">\n'
            loops += f'    <link name="{rod}"><origin xyz="{_v(e * p["l"])}"/></link>\n'
            loops += f'    <link name="platform"><origin xyz="{_v(p["r"] * u + off)}"/></link>\n  </loop>\n'
        s += _transmission(f"slider{k}")
    s += loops
    s += '  <task_frame link="platform" type="position"/>\n</robot>\n'
    return s


# --------------------------------------------------------------------------------------------------
# 6-UPS Stewart platform (hydraulic motion system class)
# --------------------------------------------------------------------------------------------------
STEWART = dict(
    Rb=1.50,  # base joint circle radius [m]
    Rp=1.00,  # platform joint circle radius [m]
    half_b=math.radians(12.0),  # half angular spacing of a base joint pair
    half_p=math.radians(12.0),  # half angular spacing of a platform joint pair (pairs offset by 60 deg)
    home_h=1.80,  # platform joint plane height above the base joint plane at home [m]
    m_platform=1500.0,  # platform + cockpit payload [kg]
    I_platform=(1250.0, 1250.0, 2000.0),  # about its COM, body axes [kg m^2]
    com_platform=(0.0, 0.0, 0.25),  # COM above the platform joint plane [m]
    m_cyl=40.0,  # cylinder (barrel) mass [kg]
    L_cyl=1.10,  # barrel length [m]
    m_rod=18.0,  # piston + rod mass [kg]
    L_rod=1.10,  # rod length [m]
    r_cyl=0.075,
    r_rod=0.04,
    stroke=0.35,  # +- stroke about home [m]
    f_max=60000.0,  # actuator force limit [N]
    cross_mass=2.0,  # base universal-joint cross [kg]
)


def make_stewart() -> str:
    p = STEWART
    ez = np.array([0, 0, 1.0])
    home = np.array([0, 0, p["home_h"]])
    s = '<?xml version="1.0"?>\n<!-- 6-UPS Stewart platform, hydraulic motion-system class (flight/driving simulator).\n'
    s += "     Kim, Kang & Lee 2000 give no numbers; geometry, masses and inertias are chosen to be those of a\n"
    s += "     typical 6-6 hydraulic motion base with a ~1.5 t payload (see docs/robots.md for every value).\n"
    s += "     Universal joint at the base, actuated prismatic leg, ball closure at the platform.\n"
    s += "     Generated by tools/generate_urdf.py. -->\n"
    s += '<robot name="stewart">\n  <link name="world"/>\n'
    s += '  <link name="base">\n' + _inertial(1000.0, (0, 0, -0.05), _disc_inertia(1000.0, 1.7, 0.1))
    s += _visual('<cylinder radius="1.7" length="0.1"/>', xyz=(0, 0, -0.05), color="0.3 0.3 0.3 1") + "  </link>\n"
    s += '  <joint name="base_fixed" type="fixed">\n    <parent link="world"/>\n    <child link="base"/>\n'
    s += '    <origin xyz="0 0 0" rpy="0 0 0"/>\n  </joint>\n'
    Ip = np.diag(p["I_platform"])
    s += '  <joint name="platform_free" type="floating">\n    <parent link="world"/>\n    <child link="platform"/>\n'
    s += f'    <origin xyz="{_v(home)}" rpy="0 0 0"/>\n  </joint>\n'
    s += '  <link name="platform">\n' + _inertial(p["m_platform"], p["com_platform"], Ip)
    s += _visual('<cylinder radius="1.15" length="0.08"/>', color="0.85 0.45 0.1 1")
    s += _visual('<box size="1.4 1.2 0.5"/>', xyz=(0, 0, 0.3), color="0.9 0.9 0.9 1") + "  </link>\n"
    loops = ""
    for i in range(6):
        k = i + 1
        pair, sgn = divmod(i, 2)
        sgn = 1 if sgn else -1
        ab = 2 * math.pi * pair / 3 + sgn * p["half_b"]
        ap = 2 * math.pi * pair / 3 + sgn * (math.pi / 3 - p["half_p"])
        B = p["Rb"] * np.array([math.cos(ab), math.sin(ab), 0.0])
        P = p["Rp"] * np.array([math.cos(ap), math.sin(ap), 0.0])
        Pw = home + P
        L0 = float(np.linalg.norm(Pw - B))
        e = (Pw - B) / L0
        a1 = np.cross(e, ez)
        a1 /= np.linalg.norm(a1)
        a2 = np.cross(e, a1)
        a2 /= np.linalg.norm(a2)
        leg = f"leg{k}"
        s += _universal("base", leg, B, a1, a2, p["cross_mass"], 0.01, f"{leg}_cylinder")
        Ic = _rod_inertia(p["m_cyl"], p["L_cyl"], p["r_cyl"], e, dumbbell=False)
        s += f'  <link name="{leg}_cylinder">\n' + _inertial(p["m_cyl"], e * p["L_cyl"] / 2, Ic)
        s += _visual(f'<cylinder radius="{p["r_cyl"]}" length="{p["L_cyl"]}"/>', xyz=e * p["L_cyl"] / 2,
                     rpy=_rpy_z_to(e), color="0.2 0.4 0.8 1") + "  </link>\n"
        s += f'  <joint name="{leg}" type="prismatic">\n    <parent link="{leg}_cylinder"/>\n    <child link="{leg}_rod"/>\n'
        s += f'    <origin xyz="0 0 0" rpy="0 0 0"/>\n    <axis xyz="{_v(e)}"/>\n'
        s += f'    <limit lower="{-p["stroke"]}" upper="{p["stroke"]}" effort="{p["f_max"]}" velocity="1"/>\n  </joint>\n'
        Ir = _rod_inertia(p["m_rod"], p["L_rod"], p["r_rod"], e, dumbbell=False)
        c_rod = e * (L0 - p["L_rod"] / 2)
        s += f'  <link name="{leg}_rod">\n' + _inertial(p["m_rod"], c_rod, Ir)
        s += _visual(f'<cylinder radius="{p["r_rod"]}" length="{p["L_rod"]}"/>', xyz=c_rod, rpy=_rpy_z_to(e),
                     color="0.75 0.75 0.75 1") + "  </link>\n"
        s += _transmission(leg)
        loops += f'  <loop name="{leg}_top" type="ball">\n    <link name="{leg}_rod"><origin xyz="{_v(e * L0)}"/></link>\n'
        loops += f'    <link name="platform"><origin xyz="{_v(P)}"/></link>\n  </loop>\n'
    s += loops
    s += '  <task_frame link="platform" type="pose"/>\n</robot>\n'
    return s


def main() -> None:
    (ROOT / "urdf").mkdir(exist_ok=True)
    (ROOT / "urdf" / "p2us.urdf").write_text(make_p2us(lumped=False))
    (ROOT / "urdf" / "p2us_lumped.urdf").write_text(make_p2us(lumped=True))
    (ROOT / "urdf" / "stewart.urdf").write_text(make_stewart())
    print("wrote urdf/p2us.urdf, urdf/p2us_lumped.urdf, urdf/stewart.urdf")


if __name__ == "__main__":
    main()
