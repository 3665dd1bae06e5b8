"""Physical constants and the standard atmosphere, written once for every package.

``G0`` is standard gravity, the ISA's (and the vehicle model's default, ``trt_sim`` config
``g``). The ISA troposphere: ``p(h) = p0 (1 - L h / T0)^(g0 M / (R L))`` and its inverse, with
the standard sea-level values by default; a barometer model passes its own.
"""

from __future__ import annotations

import math

import numpy as np

G0 = 9.80665                # m/s^2, standard gravity
M_AIR = 0.0289644           # kg/mol, molar mass of dry air
R_GAS = 8.3144598           # J/(mol K), gas constant
ISA_P0_PA = 101325.0        # Pa, sea-level pressure
ISA_T0_K = 288.15           # K, sea-level temperature
ISA_LAPSE_K_M = 0.0065      # K/m, troposphere lapse rate
#: m, the heights a barometer's altitude may take (below the Dead Sea shore to above any
#: multirotor's ceiling); a height outside is a bad sample, rejected by every consumer.
HEIGHT_RANGE_M = (-1000.0, 20000.0)


def isa_exponent(lapse: float = ISA_LAPSE_K_M) -> float:
    """``g0 M / (R L)`` (5.2559 for the standard lapse rate)."""
    return G0 * M_AIR / (R_GAS * lapse)


def isa_pressure(h: float | np.ndarray, p0: float = ISA_P0_PA, t0: float = ISA_T0_K,
                 lapse: float = ISA_LAPSE_K_M) -> float | np.ndarray:
    """Pressure [Pa] at altitude ``h`` [m] (a float gives a float; arrays give arrays)."""
    if not isinstance(h, float):
        h = np.asarray(h, float)
    return p0 * (1.0 - lapse * h / t0) ** isa_exponent(lapse)


def isa_altitude(pressure: float, p0: float = ISA_P0_PA, t0: float = ISA_T0_K,
                 lapse: float = ISA_LAPSE_K_M) -> float:
    """Altitude [m] of ``pressure`` [Pa]; inverse of :func:`isa_pressure` (NaN below 0 Pa).

    A float gives a float, in scalar arithmetic (nodes call it per barometer sample).
    """
    inv = 1.0 / isa_exponent(lapse)
    if isinstance(pressure, float):
        if pressure < 0.0:
            return math.nan                    # as numpy's power gives (Python's: complex)
        ratio = (pressure / p0) ** inv
    else:
        ratio = (np.asarray(pressure, float) / p0) ** inv
    return t0 / lapse * (1.0 - ratio)
