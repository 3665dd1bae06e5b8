"""LQR with integral action for the TRT attitude (thesis sec. 5.3 to 5.5 and 5.8).

The plant is the linearised attitude model of trt_sim (eq. 5.4, Appendix A/B)::

    x' = A (x - x0) + B (u - u0),   x = [phi, theta, psi, p, q, r],  u = [F1 F2 F3 a1 a2 a3]

augmented with integral states of selected attitude angles (eq. 5.10)::

    x_a = [z, x],   z' = C_sel x,   A_a = [[0, C_sel], [0, A]],   B_a = [[0], [B]]

The continuous infinite-horizon LQR (eq. 5.7) gives ``K = R^-1 B_a^T S`` with
``S A_a + A_a^T S - S B_a R^-1 B_a^T S + Q = 0``, solved as ``control.lqr`` solves it without
Slycot: ``scipy.linalg.solve_continuous_are``, then ``K = solve(R, B_a^T S)`` (the same calls,
so the same gains bit for bit, without python-control's 1 s import at every controller start;
the tests compare with ``control.lqr``). The control law is
``u = u0 - K e`` with ``e = x_a - x_a,ref`` (Appendix C: ``M1 = 4.8056 - (Er_int_roll*k1[0]
...)``), so the sign of ``K`` is the one ``control.lqr`` returns for ``u = -K x``.

Gains are always stored in the firmware's 9-column layout
``[int phi, int theta, int psi, phi, theta, psi, p, q, r]`` (Appendix C); an angle that is not
integrated has a zero column there (the thesis text integrates roll and pitch only, sec. 5.5; its
firmware carries yaw too).
"""

from __future__ import annotations

import math
import pathlib
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import os
    from collections.abc import Sequence

    from trt_sim.params import VehicleParams

#: Names of the attitude angles that may be integrated, in state order.
ANGLES = ('phi', 'theta', 'psi')
#: Firmware state order (Appendix C).
STATE_NAMES = ('int_phi', 'int_theta', 'int_psi', 'phi', 'theta', 'psi', 'p', 'q', 'r')
#: Input order (sec. 5.1).
INPUT_NAMES = ('F1', 'F2', 'F3', 'a1', 'a2', 'a3')
NX = 6
NU = 6
NX_FULL = 9

#: Default design file (package data).
DEFAULT_CONFIG = pathlib.Path(__file__).resolve().parent / 'config' / 'lqr.yaml'


@dataclass(frozen=True)
class GainSet:
    """One LQR design: gains, trim and the weights they came from.

    Attributes:
        K: gain matrix, shape (6, 9), firmware column order; ``u = u0 - K e``.
        u0: trim input [N, N, N, rad, rad, rad] (sec. 5.2, u2), shape (6,).
        poles: closed-loop eigenvalues of the augmented design model [1/s].
        name: label shown on the controller status (e.g. ``thesis-5.8``).
        Q: state weight of the augmented design (n_a x n_a, n_a = 6 + number integrated).
        R: input weight (6 x 6).
        integrate: which angles (indices into ``ANGLES``) carry an integral state.
    """

    K: np.ndarray
    u0: np.ndarray
    poles: np.ndarray
    name: str = 'unnamed'
    Q: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    R: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    integrate: tuple = (0, 1, 2)

    def __post_init__(self) -> None:
        """Check shapes and finiteness; arrays are copied read-only so the set is immutable."""
        K = np.array(self.K, dtype=float)
        u0 = np.array(self.u0, dtype=float).reshape(-1)
        if K.shape != (NU, NX_FULL):
            raise ValueError(f'GainSet {self.name!r}: K must be {NU}x{NX_FULL}, got {K.shape}')
        if u0.shape != (NU,):
            raise ValueError(f'GainSet {self.name!r}: u0 must have {NU} entries, got {u0.shape}')
        if not (np.all(np.isfinite(K)) and np.all(np.isfinite(u0))):
            raise ValueError(f'GainSet {self.name!r}: K and u0 must be finite')
        for attr, arr in (('K', K), ('u0', u0), ('poles', np.array(self.poles)),
                          ('Q', np.array(self.Q, dtype=float)),
                          ('R', np.array(self.R, dtype=float))):
            arr.setflags(write=False)
            object.__setattr__(self, attr, arr)
        object.__setattr__(self, 'integrate', tuple(int(i) for i in self.integrate))


def integrate_indices(integrate: list[str] | tuple) -> tuple:
    """Normalise an integral selection (names like ``'phi'`` or indices 0..2) to sorted indices."""
    out = []
    for item in integrate:
        if isinstance(item, str):
            if item not in ANGLES:
                raise ValueError(f'cannot integrate {item!r}: choose from {ANGLES}')
            out.append(ANGLES.index(item))
        else:
            idx = int(item)
            if idx not in (0, 1, 2):
                raise ValueError(f'integral index {item!r} out of range 0..2')
            out.append(idx)
    if len(set(out)) != len(out):
        raise ValueError(f'integral selection {list(integrate)!r} has duplicates')
    return tuple(sorted(out))


def augment(A: np.ndarray, B: np.ndarray, integrate: tuple = (0, 1, 2)) -> tuple:
    """Build the integral-augmented model of eq. 5.10.

    Args:
        A: (6, 6) state matrix [1/s]; B: (6, 6) input matrix.
        integrate: angles to integrate (names or indices into ``ANGLES``).

    Returns:
        (A_a, B_a): ``A_a = [[0, C_sel], [0, A]]``, ``B_a = [[0], [B]]`` with ``C_sel`` the rows
        of the identity that select the integrated angles.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    if A.shape != (NX, NX):
        raise ValueError(f'A must be {NX}x{NX}, got {A.shape}')
    if B.shape != (NX, NU):
        raise ValueError(f'B must be {NX}x{NU}, got {B.shape}')
    idx = integrate_indices(integrate)
    ni = len(idx)
    C_sel = np.eye(NX)[list(idx)] if ni else np.zeros((0, NX))
    Aa = np.zeros((ni + NX, ni + NX))
    Aa[:ni, ni:] = C_sel
    Aa[ni:, ni:] = A
    Ba = np.zeros((ni + NX, NU))
    Ba[ni:, :] = B
    return Aa, Ba


def expand_gain(K_design: np.ndarray, integrate: tuple) -> np.ndarray:
    """Place a (6, 6 + n_i) design gain into the firmware's 9-column layout (zeros elsewhere)."""
    idx = integrate_indices(integrate)
    K_design = np.asarray(K_design, dtype=float)
    if K_design.shape != (NU, NX + len(idx)):
        raise ValueError(f'design gain must be {NU}x{NX + len(idx)}, got {K_design.shape}')
    K = np.zeros((NU, NX_FULL))
    for col, i in enumerate(idx):
        K[:, i] = K_design[:, col]
    K[:, 3:] = K_design[:, len(idx):]
    return K


def design_columns(integrate: Sequence[int]) -> list[int]:
    """Indices of the 9 firmware columns that the design with ``integrate`` uses, in order."""
    idx = integrate_indices(integrate)
    return list(idx) + list(range(3, NX_FULL))


def validate_weights(Q: np.ndarray, R: np.ndarray, n: int, m: int = NU,
                     tol: float = 1e-10) -> tuple:
    """Check LQR weights; raise ``ValueError`` with the reason.

    Q must be (n, n), finite, symmetric and positive semi-definite; R (m, m), finite, symmetric
    and positive definite (eq. 5.7 needs R^-1).
    """
    Q = np.asarray(Q, dtype=float)
    R = np.asarray(R, dtype=float)
    if Q.shape != (n, n):
        raise ValueError(f'Q must be {n}x{n} for this design, got {Q.shape}')
    if R.shape != (m, m):
        raise ValueError(f'R must be {m}x{m}, got {R.shape}')
    for name, M in (('Q', Q), ('R', R)):
        if not np.all(np.isfinite(M)):
            raise ValueError(f'{name} has NaN or Inf entries')
        if not np.allclose(M, M.T, rtol=0, atol=tol * max(1.0, np.abs(M).max())):
            raise ValueError(f'{name} is not symmetric')
    eq = np.linalg.eigvalsh(0.5 * (Q + Q.T))
    if eq.min() < -tol * max(1.0, np.abs(eq).max()):
        raise ValueError(f'Q is not positive semi-definite (smallest eigenvalue {eq.min():.3g})')
    er = np.linalg.eigvalsh(0.5 * (R + R.T))
    if er.min() <= tol * max(1.0, np.abs(er).max()):
        raise ValueError(f'R is not positive definite (smallest eigenvalue {er.min():.3g})')
    return Q, R


def check_stabilisable(A: np.ndarray, B: np.ndarray, tol: float = 1e-9) -> None:
    """PBH test: for every eigenvalue with Re >= 0, ``rank [lambda I - A, B] = n``.

    Raises ``ValueError`` naming the uncontrollable unstable mode.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    n = A.shape[0]
    for lam in np.unique(np.round(np.linalg.eigvals(A), 9)):
        if lam.real < -tol:
            continue
        M = np.hstack([lam * np.eye(n) - A, B.astype(complex)])
        s = np.linalg.svd(M, compute_uv=False)
        rank = int(np.sum(s > tol * max(1.0, s.max())))
        if rank < n:
            raise ValueError(f'(A, B) is not stabilisable: mode at {lam:.4g} is uncontrollable '
                             f'(PBH rank {rank} < {n})')


def bryson(max_x: np.ndarray, max_u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bryson's rule (eq. 5.8): ``Q_ii = 1 / max x_i^2``, ``R_jj = 1 / max u_j^2``.

    Args:
        max_x: maximum acceptable value of each (augmented) state, in its unit
            (rad s, rad, rad/s). ``inf`` gives a zero weight (state not penalised).
        max_u: maximum acceptable value of each input deviation [N, rad]; finite and > 0.

    Returns:
        (Q, R) diagonal matrices.
    """
    max_x = np.asarray(max_x, dtype=float).reshape(-1)
    max_u = np.asarray(max_u, dtype=float).reshape(-1)
    if np.any(np.isnan(max_x)) or np.any(max_x <= 0):
        raise ValueError('Bryson: maximum state values must be > 0 (inf: not penalised)')
    if np.any(~np.isfinite(max_u)) or np.any(max_u <= 0):
        raise ValueError('Bryson: maximum input values must be finite and > 0')
    return np.diag(1.0 / max_x ** 2), np.diag(1.0 / max_u ** 2)


def lqr_design(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, u0: np.ndarray,
               integrate: tuple = (0, 1, 2), name: str = 'unnamed') -> GainSet:
    """Solve the integral-augmented LQR (eq. 5.7, 5.10) and return a :class:`GainSet`.

    Args:
        A, B: linearised attitude model (6 x 6 each) about (x0 = 0, u0) from trt_sim.
        Q: (n_a, n_a) state weight in the augmented order (integrated angles first).
        R: (6, 6) input weight.
        u0: trim input [N N N rad rad rad].
        integrate: angles carrying an integral state (names or indices).
        name: label of the gain set.
    """
    from scipy.linalg import solve_continuous_are

    idx = integrate_indices(integrate)
    Aa, Ba = augment(A, B, idx)
    Q, R = validate_weights(Q, R, Aa.shape[0])
    check_stabilisable(Aa, Ba)
    Aa, Ba, Q, R = (np.array(m, ndmin=2, dtype=float) for m in (Aa, Ba, Q, R))
    try:                                   # control.lqr -> control.care(method='scipy')
        S = solve_continuous_are(Aa, Ba, Q, R)
        K = np.linalg.solve(R, Ba.T @ S)
        E, _ = np.linalg.eig(Aa - Ba @ K)
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise ValueError(f'LQR has no stabilising solution: {exc}') from exc
    K = np.asarray(K, dtype=float)
    poles = np.sort_complex(np.asarray(E, dtype=complex))
    if np.any(poles.real >= 0):
        raise ValueError('LQR did not stabilise the design model (check that Q makes the '
                         'unstable modes detectable)')
    return GainSet(K=expand_gain(K, idx), u0=np.asarray(u0, dtype=float), poles=poles,
                   name=name, Q=Q, R=R, integrate=idx)


def closed_loop_poles(A: np.ndarray, B: np.ndarray, gains: GainSet) -> np.ndarray:
    """Eigenvalues of ``A_a - B_a K`` [1/s] for ``gains`` on the model (A, B)."""
    Aa, Ba = augment(A, B, gains.integrate)
    Kd = gains.K[:, design_columns(gains.integrate)]
    return np.sort_complex(np.linalg.eigvals(Aa - Ba @ Kd))


def loop_margins(A: np.ndarray, B: np.ndarray, gains: GainSet) -> list[dict]:
    """Gain and phase margins per loop at the plant input, one loop broken, the others closed.

    For input j the loop transfer function is ``L_j(s) = k_j (sI - A_j)^-1 b_j`` with
    ``A_j = A_a - sum_{i != j} b_i k_i`` (the loop is opened at the actuator j, negative feedback).
    Margins come from ``control.stability_margins``.

    Returns:
        list of 6 dicts ``{'input', 'gain_margin', 'gain_margin_db', 'phase_margin_deg',
        'w_gain_crossover', 'w_phase_crossover'}``; an infinite gain margin is ``inf``.
    """
    import control

    Aa, Ba = augment(A, B, gains.integrate)
    Kd = gains.K[:, design_columns(gains.integrate)]
    out = []
    for j in range(NU):
        others = [i for i in range(NU) if i != j]
        Aj = Aa - Ba[:, others] @ Kd[others, :]
        sys_j = control.ss(Aj, Ba[:, [j]], Kd[[j], :], np.zeros((1, 1)))
        gm, pm, _sm, wpc, wgc, _wms = control.stability_margins(sys_j, returnall=False)
        gm = float(gm) if gm is not None else math.inf
        gm = math.inf if (not math.isfinite(gm) or gm <= 0) else gm
        out.append({
            'input': INPUT_NAMES[j],
            'gain_margin': gm,
            'gain_margin_db': 20 * math.log10(gm) if math.isfinite(gm) else math.inf,
            'phase_margin_deg': float(pm) if pm is not None and math.isfinite(pm) else math.inf,
            'w_gain_crossover': float(wgc) if wgc is not None else math.nan,
            'w_phase_crossover': float(wpc) if wpc is not None else math.nan,
        })
    return out


# ----------------------------------------------------------------------------- configuration

def load_config(path: str | os.PathLike | None = None) -> dict:
    """Read the LQR design YAML (default: the package's ``config/lqr.yaml``, sec. 5.8 tuning).

    Expected keys: ``name`` (str), ``integrate`` (list of angle names), ``q_diag`` (list, augmented
    order), ``r_diag`` (6 values); optional ``q`` / ``r`` full matrices instead of the diagonals;
    optional ``controller`` block (constants for the controller and firmware header).
    """
    path = pathlib.Path(path) if path is not None else DEFAULT_CONFIG
    data = read_yaml_mapping(path, 'LQR config')
    data['_path'] = str(path)
    return data


def read_yaml_mapping(path: pathlib.Path, what: str) -> dict:
    """Read a YAML file with a mapping at the top; ``ValueError`` names ``what`` and ``path``.

    Within :mod:`trt_common.safe_yaml`'s limits (size, aliases, expanded size); a syntax
    error is one line naming the line and column.
    """
    from trt_common.safe_yaml import load_file

    path = pathlib.Path(path)
    if not path.is_file():
        raise ValueError(f'{what} {path} does not exist')
    data = load_file(path, what)
    if not isinstance(data, dict):
        raise ValueError(f'{what} {path}: top level must be a mapping')
    return dict(data)


def weights_from_config(cfg: dict) -> tuple:
    """Return (Q, R, integrate, name) from a config mapping (see :func:`load_config`)."""
    try:
        integrate = integrate_indices(cfg.get('integrate', list(ANGLES)))
        n = NX + len(integrate)
        if 'q' in cfg:
            Q = np.array(cfg['q'], dtype=float)
        else:
            q = np.array(cfg['q_diag'], dtype=float).reshape(-1)
            if q.size != n:
                raise ValueError(f'q_diag needs {n} entries for integrate={list(integrate)}, '
                                 f'got {q.size}')
            Q = np.diag(q)
        if 'r' in cfg:
            R = np.array(cfg['r'], dtype=float)
        else:
            r = np.array(cfg['r_diag'], dtype=float).reshape(-1)
            if r.size != NU:
                raise ValueError(f'r_diag needs {NU} entries, got {r.size}')
            R = np.diag(r)
    except KeyError as exc:
        raise ValueError(f'LQR config is missing key {exc}') from exc
    except (TypeError, ValueError) as exc:
        if isinstance(exc, ValueError) and str(exc).startswith(('q_diag', 'r_diag', 'cannot')):
            raise
        raise ValueError(f'LQR config: bad weight values: {exc}') from exc
    validate_weights(Q, R, n)
    return Q, R, integrate, str(cfg.get('name', 'unnamed'))


def plant(params: VehicleParams | None = None, linearization: str = 'thesis_u2') -> tuple:
    """Linearised model from trt_sim: ``(A, B, u0)`` about x0 = 0 (eq. 5.4, Appendix A).

    Args:
        params: a trt_sim ``VehicleParams`` (default: trt_sim's default parameters).
        linearization: ``'thesis_u2'`` linearises at the thesis TRT trim u2 of sec. 5.2 (the
            point of Appendix B and of the firmware gains) and returns u0 = u2; ``'trim'`` uses
            ``trt_sim.trim.trim(params, config='trt').u0`` (consistent with perturbed params).
    """
    from trt_sim import linearize as sim_lin
    from trt_sim.params import default_params

    if params is None:
        params = default_params()
    if linearization == 'thesis_u2':
        u0 = np.array(sim_lin.U2_THESIS, dtype=float)
    elif linearization == 'trim':
        from trt_sim.trim import trim
        u0 = np.asarray(trim(params, config='trt').u0, dtype=float)
    else:
        raise ValueError(f"linearization must be 'thesis_u2' or 'trim', got {linearization!r}")
    A, B = sim_lin.jacobians(np.zeros(NX), u0, params)
    return np.asarray(A, dtype=float), np.asarray(B, dtype=float), u0


def design_from_config(path: str | os.PathLike | None = None, params: VehicleParams | None = None,
                       model: tuple | None = None) -> GainSet:
    """Design the gain set the config file describes on trt_sim's model.

    Args:
        path: LQR YAML (default: package ``config/lqr.yaml``).
        params: trt_sim ``VehicleParams`` (default parameters if None).
        model: optional ``(A, B, u0)`` to use instead of trt_sim's (for tests).
    """
    cfg = load_config(path)
    Q, R, integrate, name = weights_from_config(cfg)
    lin = str(cfg.get('linearization', 'thesis_u2'))
    A, B, u0 = model if model is not None else plant(params, lin)
    return lqr_design(A, B, Q, R, u0, integrate, name)


# ----------------------------------------------------------------------------- thesis fit

#: Gain entries of Appendix C that survived the OCR: (row, column, value), 0-based,
#: firmware column order. Used by :func:`fit_q_entry` and by the tests.
APPENDIX_C_GAINS = (
    *[(0, j, v) for j, v in enumerate(
        (-22.3474, -7.3037, 0.4259, -7.9113, -2.6128, 0.1605, -1.3110, -0.4381, 0.0284))],
    *[(1, j, v) for j, v in enumerate(
        (22.3450, -7.3162, -0.5557, 7.9106, -2.6175, -0.2067, 1.3109))],
    (2, 1, 29.8593),
    *[(5, j, v) for j, v in enumerate(
        (-0.1750, -0.1595, 4.5193, -0.0636, -0.0571, 1.6151, -0.0109, -0.0096, 0.2705))],
)
#: Roll/pitch columns (firmware order): int phi, int theta, phi, theta, p, q.
ROLL_PITCH_COLUMNS = (0, 1, 3, 4, 6, 7)
#: Yaw columns: int psi, psi, r.
YAW_COLUMNS = (2, 5, 8)


def fit_q_entry(A: np.ndarray, B: np.ndarray, u0: np.ndarray, q_diag: np.ndarray,
                r_diag: np.ndarray, index: int, entries: Sequence[tuple[int, int, float]],
                bounds: tuple[float, float] = (1e-3, 1e4)) -> tuple[float, float]:
    """Fit one diagonal Q entry so the LQR gain matches given gain entries (least squares).

    Minimises ``sum ((K_ij(q) - k_ij) / k_ij)^2`` over the listed entries, in ``log q``
    (bounded scalar search). Used to recover the Q entry lost in the OCR of sec. 5.8 (index 2,
    the weight on int psi) from the Appendix C gains in the yaw columns.

    Returns:
        (q_fit, rms_relative_error).
    """
    from scipy.optimize import minimize_scalar

    q_diag = np.array(q_diag, dtype=float)
    R = np.diag(np.asarray(r_diag, dtype=float))
    entries = list(entries)

    def cost(logq: float) -> float:
        q = q_diag.copy()
        q[index] = math.exp(logq)
        K = lqr_design(A, B, np.diag(q), R, u0, (0, 1, 2)).K
        return sum(((K[i, j] - v) / v) ** 2 for i, j, v in entries)

    res = minimize_scalar(cost, bounds=(math.log(bounds[0]), math.log(bounds[1])),
                          method='bounded', options={'xatol': 1e-6})
    return math.exp(res.x), math.sqrt(res.fun / len(entries))


def gains_from_matrix(K: np.ndarray, u0: np.ndarray, name: str = 'manual',
                      integrate: Sequence[int] = (0, 1, 2), model: tuple | None = None,
                      params: VehicleParams | None = None) -> GainSet:
    """A :class:`GainSet` from a directly given gain (for 'gains can be set directly').

    Args:
        K: (6, 9) gain, firmware column order; u0: trim input (6,).
        integrate: angles whose integral columns are used (others must be zero).
        model: ``(A, B, u0)`` for the pole computation (default: trt_sim's, :func:`plant`).

    Raises ``ValueError`` for a wrong shape, non-finite entries, non-zero columns of angles
    that are not integrated, or a gain that does not stabilise the design model.
    """
    idx = integrate_indices(integrate)
    K = np.asarray(K, dtype=float)
    if K.shape != (NU, NX_FULL):
        raise ValueError(f'K must be {NU}x{NX_FULL}, got {K.shape}')
    unused = [i for i in range(3) if i not in idx]
    if unused and np.any(K[:, unused] != 0):
        raise ValueError('K has non-zero integral columns for angles that are not integrated')
    A, B, _ = model if model is not None else plant(params)
    g = GainSet(K=K, u0=u0, poles=np.zeros(0), name=name, integrate=idx)
    poles = closed_loop_poles(A, B, g)
    if np.any(poles.real >= 0):
        raise ValueError(f'gain set {name!r} does not stabilise the design model '
                         f'(max Re pole {poles.real.max():.3g})')
    return GainSet(K=K, u0=u0, poles=poles, name=name, integrate=idx)
