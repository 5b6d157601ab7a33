"""Discrete-gust inputs of a loads campaign: the CS-25.341(a) 1-cosine gust.

Formula (EASA CS-25, Book 1, CS 25.341(a); the same in FAR 25.341(a)):
the gust velocity along the flight path ``s`` [m] is

    U(s) = (U_ds / 2) [1 - cos(pi s / H)]        for 0 <= s <= 2 H,

with the gust gradient H [m] (half the gust length) between 9 m and 107 m
and the design gust velocity (equivalent airspeed, EAS)

    U_ds = U_ref F_g (H / 107)^(1/6)             [m/s EAS]

* U_ref (CS 25.341(a)(5)(i)): 17.07 m/s EAS at sea level, decreasing
  linearly to 13.41 m/s EAS at 4572 m (15 000 ft), then linearly to
  6.36 m/s EAS at 18 288 m (60 000 ft).
* F_g, the flight profile alleviation factor (CS 25.341(a)(6)): at sea level
  ``F_g = (F_gz + F_gm) / 2`` with ``F_gz = 1 - Z_mo / 76 200`` (Z_mo the
  maximum operating altitude [m]) and ``F_gm = sqrt(R2 tan(pi R1 / 4))``,
  R1 = MLW/MTOW, R2 = MZFW/MTOW; it rises linearly to 1 at Z_mo.

These are the formulas, for building load matrices; this is not a
certification tool (no V_B/V_C/V_D speeds, no tuning of H against the
aircraft's response, no 1 g trim of a free aircraft).  The load file's
``one_minus_cosine`` gust (docs/theory/gusts.md) has the full length
``L_g = 2 H`` and the amplitude ``w0 = U_ds`` (true airspeed: ``U_ds
sqrt(rho_0 / rho)``, ISA sea-level density rho_0 = 1.225 kg/m^3).
"""

from __future__ import annotations

import math

__all__ = ["RHO_0", "H_MIN", "H_MAX", "reference_gust_velocity", "alleviation_factor",
           "design_gust_velocity", "discrete_gust_entry"]

#: ISA sea-level density [kg/m^3] (EAS -> TAS)
RHO_0 = 1.225
#: gust gradient range of CS 25.341(a)(2) [m]
H_MIN, H_MAX = 9.0, 107.0
#: (altitude [m], U_ref [m/s EAS]) of CS 25.341(a)(5)(i), linear between
_U_REF = ((0.0, 17.07), (4572.0, 13.41), (18288.0, 6.36))


def reference_gust_velocity(altitude: float) -> float:
    """U_ref [m/s EAS] at ``altitude`` [m] (0..18 288 m)."""
    h = float(altitude)
    if not (_U_REF[0][0] <= h <= _U_REF[-1][0]):
        raise ValueError(f"altitude {h:g} m is outside the CS-25 U_ref table "
                         f"(0 to {_U_REF[-1][0]:g} m)")
    for (h0, u0), (h1, u1) in zip(_U_REF, _U_REF[1:]):
        if h <= h1:
            return u0 + (u1 - u0) * (h - h0) / (h1 - h0)
    return _U_REF[-1][1]            # pragma: no cover (h == top)


def alleviation_factor(altitude: float, Z_mo: float, R1: float, R2: float) -> float:
    """F_g [-] at ``altitude`` [m] for the maximum operating altitude Z_mo
    [m] and the weight ratios R1 = MLW/MTOW, R2 = MZFW/MTOW."""
    F_gz = 1.0 - Z_mo / 76200.0
    F_gm = math.sqrt(R2 * math.tan(math.pi * R1 / 4.0))
    F0 = 0.5 * (F_gz + F_gm)
    h = min(max(float(altitude), 0.0), Z_mo)
    return F0 + (1.0 - F0) * (h / Z_mo if Z_mo > 0 else 1.0)


def design_gust_velocity(H: float, altitude: float, F_g: float = 1.0) -> float:
    """U_ds = U_ref(altitude) F_g (H / 107)^(1/6) [m/s EAS]; H [m] in
    9..107 m."""
    H = float(H)
    if not (H_MIN <= H <= H_MAX):
        raise ValueError(f"gust gradient H = {H:g} m is outside CS 25.341(a)'s "
                         f"{H_MIN:g}..{H_MAX:g} m")
    return reference_gust_velocity(altitude) * float(F_g) * (H / H_MAX) ** (1.0 / 6.0)


def discrete_gust_entry(H, altitude, F_g=1.0, rho=None, sign=1.0, start=0.0,
                        base=None) -> dict:
    """A load file ``one_minus_cosine`` gust entry (plain data) for the
    CS-25 gust of gradient H [m] at ``altitude`` [m]: length 2H, amplitude
    ``sign U_ds`` in EAS, or in TAS when the air density ``rho``
    [kg/m^3] is given.  ``base``: an existing entry whose other keys
    (direction, reference) are kept."""
    U = design_gust_velocity(H, altitude, F_g)
    if rho is not None:
        U *= math.sqrt(RHO_0 / float(rho))
    entry = dict(base or {})
    entry.update(type="one_minus_cosine", length=2.0 * float(H), amplitude=float(sign) * U,
                 start=float(start))
    for k in ("sigma", "length_scale", "seed", "duration", "dt"):
        entry.pop(k, None)
    return entry
