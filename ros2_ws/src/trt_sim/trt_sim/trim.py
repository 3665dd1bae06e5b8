"""Trim (equilibrium input u0) of the TRT, thesis sec. 5.2.

The thesis solves ``h(x0, u0) -> 0`` with Matlab's fsolve. Here the residual is the 6-vector
``[world linear acceleration (m/s^2), body angular acceleration (rad/s^2)]`` of eq. 3.5 to 3.10
at rest with attitude ``x0`` (zero rates), solved by ``scipy.optimize.least_squares``.

Configurations at level attitude (sec. 5.2):

- ``'classical'``: front motors upright (a1 = a2 = 0), solve F1, F2, F3, a3 for zero angular
  acceleration and zero vertical acceleration. The lateral force of the tilted rear motor
  remains (the vehicle drifts sideways, fig. 5.1); it is reported, not hidden.
- ``'trt'``: rear motor upright (a3 = 0), front motors tilted (a1, a2 free); solve F1, F2, F3, a1,
  a2 for zero linear and angular acceleration.

At a non-zero attitude every one of the 6 inputs is free and all 6 accelerations are zeroed: the
holonomic claim (hover at, say, 5 deg roll). ``config`` then only picks the starting guess.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from scipy.optimize import least_squares

from .dynamics import linear_and_angular_accel
from .params import default_params
from .simulator import initial_state

if TYPE_CHECKING:
    from trt_sim.params import VehicleParams

CONFIGS = ('trt', 'classical')


@dataclass
class TrimResult:
    """Result of ``trim``: ``u0`` (6,) N/rad, residuals in m/s^2 and rad/s^2."""

    u0: np.ndarray                # (6,) [F1 F2 F3 a1 a2 a3], N and rad
    residual: float               # norm of the solved equations at u0
    full_residual: float          # norm of all 6 accelerations at u0 (includes unsolved ones)
    converged: bool               # solver success and residual below tolerance
    config: str                   # 'trt', 'classical', or 'holonomic' (non-zero attitude)
    attitude: np.ndarray          # (3,) rad, Euler angles of x0 (eq. 3.2 convention)
    linear_accel: np.ndarray      # (3,) m/s^2 world, at u0
    angular_accel: np.ndarray     # (3,) rad/s^2 body, at u0
    lateral_force: np.ndarray     # (3,) N world, unbalanced horizontal force (classical)
    free_inputs: tuple = field(default=())  # indices of u solved for
    message: str = ''

    def as_dict(self) -> dict:
        """JSON-able dict of the result."""
        return {
            'u0': [float(v) for v in self.u0],
            'residual': float(self.residual),
            'full_residual': float(self.full_residual),
            'converged': bool(self.converged),
            'config': self.config,
            'attitude_deg': [math.degrees(v) for v in self.attitude],
            'linear_accel': [float(v) for v in self.linear_accel],
            'angular_accel': [float(v) for v in self.angular_accel],
            'lateral_force': [float(v) for v in self.lateral_force],
            'free_inputs': list(self.free_inputs),
            'message': self.message,
        }


def _guess(params: VehicleParams) -> np.ndarray:
    """Hover guess: vertical thrusts in static moment balance about the body y axis."""
    w = params.mass * params.g
    l1x, l3x = params.arms[0, 0], params.arms[2, 0]
    f3 = w * l1x / (l1x - l3x)
    ff = (w - f3) / 2
    return np.array([ff, ff, f3, 0.0, 0.0, 0.0])


def trim(params: VehicleParams | None = None, config: str = 'trt',
         attitude: tuple = (0.0, 0.0, 0.0), tol: float = 1e-10) -> TrimResult:
    """Solve the trim input u0 for ``config`` ('trt' or 'classical') at ``attitude`` (rad).

    Returns ``TrimResult``. Raises ``ValueError`` for an unknown config or non-finite attitude.
    """
    p = params if params is not None else default_params()
    if config not in CONFIGS:
        raise ValueError(f'config: expected one of {CONFIGS}, got {config!r}')
    att = np.asarray(attitude, dtype=float)
    if att.shape != (3,) or not np.all(np.isfinite(att)):
        raise ValueError('attitude: expected 3 finite angles in rad')
    x0 = initial_state(euler=att)
    u_full = _guess(p)
    level = bool(np.all(att == 0.0))
    if not level:
        free, eqs, name = (0, 1, 2, 3, 4, 5), (0, 1, 2, 3, 4, 5), 'holonomic'
    elif config == 'classical':
        free, eqs, name = (0, 1, 2, 5), (2, 3, 4, 5), 'classical'
    else:
        free, eqs, name = (0, 1, 2, 3, 4), (0, 1, 2, 3, 4, 5), 'trt'
    if config == 'classical':
        u_full[5] = -p.k_t / abs(p.arms[2, 0])  # yaw balance by the rear tilt (guess)
    else:
        u_full[3], u_full[4] = -0.005, 0.005

    def accel(u: np.ndarray) -> np.ndarray:
        lin, ang = linear_and_angular_accel(x0, u, p)
        return np.concatenate([lin, ang])

    def resid(z: np.ndarray) -> np.ndarray:
        u = u_full.copy()
        u[list(free)] = z
        return accel(u)[list(eqs)]

    lim = p.actuators.tilt_limit
    lo = [0.0 if i < 3 else -lim for i in free]
    hi = [np.inf if i < 3 else lim for i in free]
    sol = least_squares(resid, u_full[list(free)], bounds=(lo, hi), xtol=1e-15, ftol=1e-15,
                        gtol=1e-15, max_nfev=200)
    u0 = u_full.copy()
    u0[list(free)] = sol.x
    full = accel(u0)
    res = float(np.linalg.norm(resid(sol.x)))
    lateral = p.mass * np.array([full[0], full[1], 0.0])
    return TrimResult(u0=u0, residual=res, full_residual=float(np.linalg.norm(full)),
                      converged=bool(sol.success and res < max(tol, 1e-8)), config=name,
                      attitude=att, linear_accel=full[:3], angular_accel=full[3:],
                      lateral_force=lateral, free_inputs=free, message=str(sol.message))
