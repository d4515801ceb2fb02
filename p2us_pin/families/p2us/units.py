"""Unit readings of Mazare & Taghizadeh 2019 and what its tables imply about the maneuver duration.

Two things live here, both plain arithmetic on published numbers:

* :data:`MM_READING`: what each Table 2 gain (and the disturbance) becomes in SI if the paper's model
  was written in mm, kg and s (force unit kg mm/s^2 = mN). The configs ``p2us_maneuver{1,2}_mm.toml``,
  ``p2us_maneuver{1,2}_mm_mN.toml`` and ``p2us_uncertainty_mm{,_mN}.toml`` hold these values.
* :func:`duration_bounds`: bounds on the duration T of a run from its error integrals. For any error
  e(t) >= 0 on [0, T], with IASE = int e^2, ITASE = int t e^2, ITAE = int t e:

  - ITASE <= T IASE, so T >= ITASE / IASE (the error-energy-weighted mean time t_E lies in [0, T]);
  - Cauchy-Schwarz on sqrt(t) * sqrt(t) e: ITAE^2 <= (T^2 / 2) ITASE, so T >= ITAE sqrt(2 / ITASE);
  - STD^2 <= mean(e^2) = IASE / T, so T <= IASE / STD^2 (STD of the norm or of any one component);
  - RMS^2 = IASE / T exactly when both come from one signal, so T = IASE / RMS^2;
  - Markov: at most t_E / t of the error energy lies after time t.

  Every bound is a time whatever the length unit, provided the quantities it combines share it.
"""

from __future__ import annotations

import math

from .paper import LEVELS, PAPER

#: gain -> (unit in our SI controllers, unit if the paper worked in mm, factor SI value / paper number)
MM_READING = {
    "FL.kp": ("1/s^2", "1/s^2", 1.0),
    "FL.kd": ("1/s", "1/s", 1.0),
    "SM.lam": ("1/s", "1/s", 1.0),
    "SM.b": ("m/s^2", "mm/s^2", 1e-3),      # SM: M b tanh(S/tau), b an acceleration bound
    "SM.tau": ("m/s", "mm/s", 1e-3),        # not in the paper (our ASSUMPTION 0.01)
    "ABS.zeta": ("kg^2/s^2", "kg^2/s^2", 1.0),  # dD/dt = -zeta M^-T S: [N/s] / [m/(kg s)], no length
    "ABS.lam": ("1/s", "1/s", 1.0),
    "ABS.eps": ("1/s", "1/s", 1.0),
    "ABS.b": ("1/s", "1/s", 1.0),           # ABS: M b S with S [m/s]
    "ABS.gamma": ("m/s", "mm/s", 1e-3),     # gamma M b tanh(S/tau): gamma b an acceleration bound
    "ABS.tau": ("m/s", "mm/s", 1e-3),       # not in the paper (our ASSUMPTION 0.01)
    "disturbance.amplitude": ("N", "N converted (mm_N) or mN as written (mm_mN)", 1.0),
}
#: the disturbance factor of the second mm reading: "2, 3, 4" in the mm model's force unit (mN)
MM_MN_DISTURBANCE_FACTOR = 1e-3
TABLE2 = {"kp": 127.3752, "kd": 4.9863, "zeta": 0.0512, "lam": 3.2843, "eps": 2.9827, "b": 1.9789,
          "gamma": 1.1258}


def duration_bounds(itae=None, iase=None, itase=None, rms=None, std=None) -> dict:
    """Bounds on the duration T [s] from one run's error figures (all in the same length unit).

    Returns {"t_energy": ITASE/IASE (T >= it), "t_cs": ITAE sqrt(2/ITASE) (T >= it),
    "t_lower": the larger of the two, "t_rms": IASE/RMS^2 (T = it), "t_upper": IASE/STD^2 (T <= it)};
    a key whose inputs are missing is None.
    """
    def ok(*xs):
        return all(x is not None and math.isfinite(x) and x > 0 for x in xs)

    out = {"t_energy": itase / iase if ok(itase, iase) else None,
           "t_cs": itae * math.sqrt(2.0 / itase) if ok(itae, itase) else None,
           "t_rms": iase / rms**2 if ok(iase, rms) else None,
           "t_upper": iase / std**2 if ok(iase, std) else None}
    lows = [v for v in (out["t_energy"], out["t_cs"]) if v is not None]
    out["t_lower"] = max(lows) if lows else None
    return out


def energy_after(t_energy: float, t: float) -> float:
    """Upper bound (Markov) on the share of the error energy int e^2 that lies after time t."""
    return min(1.0, t_energy / t)


def paper_duration_rows(length_unit: str = "m") -> list[dict]:
    """One row per published (table, controller): its figures and :func:`duration_bounds`.

    ``length_unit``: the unit the tables (ITAE, IASE, ITASE, Table 4's STD) are read in, "m" or "mm";
    the RMS figures are given in mm in the paper's text and are converted to it. Table 3 (maneuver 1,
    30 % uncertainty) is bounded above with Table 4's STD at 25 % and at 35 % (the levels around 30 %);
    Table 5 (maneuver 2) has no published STD.
    """
    if length_unit not in ("m", "mm"):
        raise ValueError(f"length_unit must be 'm' or 'mm', not {length_unit!r}")
    rms_scale = 1e-3 if length_unit == "m" else 1.0
    rows = []
    for man, table in (("maneuver1", "Table 3"), ("maneuver2", "Table 5")):
        pub = PAPER[man]
        for c in ("FL", "SM", "ABS"):
            rms = pub["rms_mm"].get(c)
            row = {"table": table, "controller": c, "itae": pub["itae"][c], "iase": pub["iase"][c],
                   "itase": pub["itase"][c], "rms": None if rms is None else rms * rms_scale}
            row.update(duration_bounds(row["itae"], row["iase"], row["itase"], row["rms"]))
            if man == "maneuver1":
                std = PAPER["uncertainty_std"][c]
                for lvl in (0.25, 0.35):
                    s = std[LEVELS.index(lvl)]
                    row[f"std_{round(100 * lvl)}"] = s
                    row[f"t_upper_{round(100 * lvl)}"] = duration_bounds(iase=row["iase"], std=s)["t_upper"]
            rows.append(row)
    return rows
