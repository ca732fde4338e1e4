"""The two phases of a sliding building as first-order linear systems in complex modal form.

State x = [u_f, u_f'] (floor displacements relative to the base mat and their rates).

Stick (paper eq. 4):  M_f u'' + C_f u' + K_f u = -M_f r ug''          -> x' = A x + b ug''
Slip  (eqs. 7-8 with the base row eliminated): the base equation
    (M_f r)^T u'' + m_t ub'' = -m_t ug'' - F
gives ub'' and, substituted into the floor rows,
    (M_f - M_f r r^T M_f / m_t) u'' + C_f u' + K_f u = M_f r F / m_t    -> x' = A x + b F
The ground motion drops out of the floors' slip equations: only the friction force drives them.

Each phase is diagonalised once, A = V diag(lam) V^-1, keeping one eigenvalue of every
conjugate pair, so x = 2 Re(V y), y = W x and y' = lam y + beta u with beta = W b. Over a
step with an input ramp u(t) = u0 + s t this has the closed form the engine uses
(kernels/propagate.py), exact for any step length: no step-size error in stick, nor in slip
under FM1/FM2, where F is constant.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

STICK, SLIP = 0, 1


@dataclass(frozen=True)
class PhaseSystems:
    """Everything the engine needs of one building, as plain arrays (phase axis first)."""
    n: int              # storeys N; arrays are sized n_dof = max(N, 1)
    m_b: float
    m_t: float
    A: np.ndarray       # (2, 2n, 2n) state matrices
    b: np.ndarray       # (2, 2n) input vectors (stick: per unit ug'', slip: per unit F)
    lam: np.ndarray     # (2, n, 2) eigenvalues (re, im)
    V: np.ndarray       # (2, 2n, n, 2)
    W: np.ndarray       # (2, n, 2n, 2)
    beta: np.ndarray    # (2, n, 2)
    cv: np.ndarray      # (2, n, 2): (M_f r)^T V_rates, so (M_f r)^T u' = 2 Re(cv . y)
    floor: np.ndarray   # (3, n): masses m_i, r^T K_f, r^T C_f
    K: np.ndarray       # (n, n)
    C: np.ndarray       # (n, n)

    @property
    def n_dof(self) -> int:
        return max(self.n, 1)


def _complex_modes(A: np.ndarray, b: np.ndarray, phase: str):
    lam, V = np.linalg.eig(A)
    if np.any(np.abs(lam.imag) <= 1e-9 * np.abs(lam)):
        eigenvalues = np.array2string(lam, precision=4, max_line_width=10**6)  # one line
        raise ValueError(f"{phase} phase has an overdamped mode (eigenvalues {eigenvalues}); "
                         "the engine needs underdamped modes (damping ratio well below 1)")
    keep = lam.imag > 0
    W = np.linalg.inv(V)[keep]
    lam, V = lam[keep], V[:, keep]
    order = np.argsort(lam.imag)
    lam, V, W = lam[order], V[:, order], W[order]
    return lam, V, W, W @ b


def _pack(z: np.ndarray) -> np.ndarray:
    return np.stack([z.real, z.imag], axis=-1)


def phase_systems(M_f: np.ndarray, K_f: np.ndarray, C_f: np.ndarray, m_b: float) -> PhaseSystems:
    """Diagonalise the stick and slip phases of a building with lumped (diagonal) masses."""
    n = M_f.shape[0]
    m_t = m_b + float(np.trace(M_f))
    if n == 0:
        return _rigid_block(m_b)
    r = np.ones(n)
    Mr = M_f @ r
    M_slip = M_f - np.outer(Mr, Mr) / m_t
    A, b, modal = [], [], []
    for name, M, load in (("stick", M_f, -r), ("slip", M_slip, None)):
        Minv = np.linalg.inv(M)
        Ap = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K_f, -Minv @ C_f]])
        bp = np.concatenate([np.zeros(n), load if load is not None else Minv @ Mr / m_t])
        A.append(Ap)
        b.append(bp)
        modal.append(_complex_modes(Ap, bp, name))
    floor = np.stack([np.diag(M_f), r @ K_f, r @ C_f])
    return PhaseSystems(
        n=n, m_b=float(m_b), m_t=m_t, A=np.array(A), b=np.array(b),
        lam=np.array([_pack(m[0]) for m in modal]),
        V=np.array([_pack(m[1]) for m in modal]),
        W=np.array([_pack(m[2]) for m in modal]),
        beta=np.array([_pack(m[3]) for m in modal]),
        cv=np.array([_pack(Mr @ m[1][n:]) for m in modal]),
        floor=floor, K=np.asarray(K_f, float), C=np.asarray(C_f, float))


def _rigid_block(m_b: float) -> PhaseSystems:
    """N = 0: one inert dummy floor (no mass, no coupling) keeps the array shapes uniform."""
    lam = np.zeros((2, 1, 2))
    lam[..., 0] = -1.0  # any non-zero eigenvalue; the dummy mode is never excited (beta = 0)
    return PhaseSystems(
        n=0, m_b=float(m_b), m_t=float(m_b), A=np.zeros((2, 2, 2)), b=np.zeros((2, 2)),
        lam=lam, V=np.zeros((2, 2, 1, 2)), W=np.zeros((2, 1, 2, 2)), beta=np.zeros((2, 1, 2)),
        cv=np.zeros((2, 1, 2)),
        floor=np.zeros((3, 1)), K=np.zeros((1, 1)), C=np.zeros((1, 1)))
