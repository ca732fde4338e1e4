"""The two phases of a sliding building as first-order linear systems in complex modal form.

State x = [u_f, u_f'] (floor displacements relative to the base mat and their rates).

Stick (paper eq. 4):  M_f u'' + C_f u' + K_f u = -M_f r ug''          -> x' = A x + b ug''
Slip  (eqs. 7-8 with the base row eliminated): the base equation
    (M_f r)^T u'' + m_t ub'' = -m_t ug'' - F - k_p ub
gives ub'' and, substituted into the floor rows,
    (M_f - M_f r r^T M_f / m_t) u'' + C_f u' + K_f u = M_f r (F + k_p ub) / m_t
                                                                    -> x' = A x + b (F + k_p ub)
k_p = W / R is the restoring stiffness of a friction pendulum of radius R (0 on a flat slider).
On the flat slider the ground motion drops out of the floors' slip equations: only the
friction force drives them, and the base follows from the momentum balance.
On a pendulum the base is held to the ground by the spring k_p, so in slip it stays a
coordinate of the modal system: the slip state is z = [u_f, ub, u_f', vb] (N + 1 degrees of
freedom, eqs. 7-8 with K_s = diag(K_f, k_p)), driven by F and ug''. Its stick modes are the
flat slider's in the same layout (ub held, vb = 0), padded with an inert mode.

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
FLAT, PENDULUM = 0, 1
ISOLATORS = {"flat": FLAT, "pendulum": PENDULUM}


@dataclass(frozen=True)
class PhaseSystems:
    """Everything the engine needs of one building, as plain arrays (phase axis first).

    n_dof = max(N, 1) floor slots; the modal arrays have n_modes slots: n_dof on a flat
    slider (state x), n_dof + 1 on a pendulum (state z = [u_f, ub, u_f', vb]).
    """
    n: int              # storeys N
    m_b: float
    m_t: float
    A: np.ndarray       # (2, 2n, 2n) state matrices of x
    b: np.ndarray       # (2, 2n) input vectors of x (stick: per unit ug'', slip: per unit F)
    lam: np.ndarray     # (2, n_modes, 2) eigenvalues (re, im)
    V: np.ndarray       # (2, 2 n_modes, n_modes, 2)
    W: np.ndarray       # (2, n_modes, 2 n_modes, 2)
    beta: np.ndarray    # (2, n_modes, 2): per unit ug'' in stick, per unit F in slip
    cv: np.ndarray      # (2, n_modes, 2): flat: (M_f r)^T V_rates, so (M_f r)^T u' = 2 Re(cv . y);
    #                     pendulum: the base speed's row of V, vb = 2 Re(cv . y)
    floor: np.ndarray   # (3, n): masses m_i, r^T K_f, r^T C_f
    K: np.ndarray       # (n, n)
    C: np.ndarray       # (n, n)
    k_p: float = 0.0    # N/m: the pendulum's restoring stiffness W / R; 0 on a flat slider
    beta_g: np.ndarray | None = None  # pendulum: (2, n_modes, 2) per unit ug'' in slip

    @property
    def n_dof(self) -> int:
        return max(self.n, 1)

    @property
    def isolator(self) -> int:
        return PENDULUM if self.k_p > 0 else FLAT

    @property
    def n_modes(self) -> int:
        return self.n_dof + self.isolator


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


def _floor_phases(M_f, K_f, C_f, m_t):
    """State matrices and input vectors of x in stick and slip (see the module's docstring)."""
    n = M_f.shape[0]
    r = np.ones(n)
    Mr = M_f @ r
    M_slip = M_f - np.outer(Mr, Mr) / m_t
    A, b = [], []
    for M, load in ((M_f, -r), (M_slip, None)):
        Minv = np.linalg.inv(M)
        A.append(np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K_f, -Minv @ C_f]]))
        b.append(np.concatenate([np.zeros(n), load if load is not None else Minv @ Mr / m_t]))
    return A, b, Mr


def phase_systems(M_f: np.ndarray, K_f: np.ndarray, C_f: np.ndarray, m_b: float,
                  k_p: float = 0.0) -> PhaseSystems:
    """Diagonalise the stick and slip phases of a building with lumped (diagonal) masses,
    on a flat slider (k_p = 0) or a friction pendulum of restoring stiffness k_p > 0."""
    if k_p > 0:
        return _pendulum(M_f, K_f, C_f, m_b, k_p)
    n = M_f.shape[0]
    m_t = m_b + float(np.trace(M_f))
    if n == 0:
        return _rigid_block(m_b)
    A, b, Mr = _floor_phases(M_f, K_f, C_f, m_t)
    modal = [_complex_modes(Ap, bp, name) for name, Ap, bp in zip(("stick", "slip"), A, b)]
    floor = np.stack([np.diag(M_f), np.ones(n) @ K_f, np.ones(n) @ C_f])
    return _packed(n, m_b, m_t, A, b, modal, [Mr @ m[1][n:] for m in modal], floor, K_f, C_f)


def _packed(n, m_b, m_t, A, b, modal, cv, floor, K, C, **pendulum) -> PhaseSystems:
    """PhaseSystems of both phases' complex modes (lam, V, W, beta) and cv, as (re, im)."""
    return PhaseSystems(
        n=n, m_b=float(m_b), m_t=m_t, A=np.array(A), b=np.array(b),
        lam=np.array([_pack(m[0]) for m in modal]),
        V=np.array([_pack(m[1]) for m in modal]),
        W=np.array([_pack(m[2]) for m in modal]),
        beta=np.array([_pack(m[3]) for m in modal]),
        cv=_pack(np.array(cv)), floor=floor, K=np.asarray(K, float), C=np.asarray(C, float),
        **pendulum)


def _rigid_block(m_b: float) -> PhaseSystems:
    """N = 0: one inert dummy floor (no mass, no coupling) keeps the array shapes uniform."""
    lam = np.zeros((2, 1, 2))
    lam[..., 0] = -1.0  # any non-zero eigenvalue; the dummy mode is never excited (beta = 0)
    return PhaseSystems(
        n=0, m_b=float(m_b), m_t=float(m_b), A=np.zeros((2, 2, 2)), b=np.zeros((2, 2)),
        lam=lam, V=np.zeros((2, 2, 1, 2)), W=np.zeros((2, 1, 2, 2)), beta=np.zeros((2, 1, 2)),
        cv=np.zeros((2, 1, 2)),
        floor=np.zeros((3, 1)), K=np.zeros((1, 1)), C=np.zeros((1, 1)))


def _embed(modes, rows: np.ndarray, nm: int):
    """Modes (lam, V, W, beta) of a state whose entries sit at `rows` of the padded pendulum
    state [u (n_dof), ub, u' (n_dof), vb], in nm slots; the slots left over are inert modes
    (lam = -1, never excited: beta = 0, W = 0)."""
    lam_p = np.full(nm, -1.0 + 0.0j)
    V_p, W_p = np.zeros((2 * nm, nm), complex), np.zeros((nm, 2 * nm), complex)
    beta_p = np.zeros(nm, complex)
    if modes is not None:
        lam, V, W, beta = modes
        m = len(lam)
        lam_p[:m], V_p[rows, :m], W_p[:m, rows], beta_p[:m] = lam, V, W, beta
    return lam_p, V_p, W_p, beta_p


def _pendulum(M_f, K_f, C_f, m_b: float, k_p: float) -> PhaseSystems:
    """A friction pendulum: slip on z = [u_f, ub, u_f', vb] with K_s = diag(K_f, k_p)
    (eqs. 7-8), stick on the floors alone as on the flat slider, both in the padded layout."""
    n = M_f.shape[0]
    nd = max(n, 1)
    nm = nd + 1
    m_t = m_b + float(np.trace(M_f))
    Mr = M_f @ np.ones(n)
    M_s = np.zeros((n + 1, n + 1))
    M_s[:n, :n], M_s[:n, n], M_s[n, :n], M_s[n, n] = M_f, Mr, Mr, m_t
    K_s, C_s = np.zeros((n + 1, n + 1)), np.zeros((n + 1, n + 1))
    K_s[:n, :n], C_s[:n, :n], K_s[n, n] = K_f, C_f, k_p
    Minv = np.linalg.inv(M_s)
    e_b = np.eye(n + 1)[n]
    A_z = np.block([[np.zeros((n + 1, n + 1)), np.eye(n + 1)], [-Minv @ K_s, -Minv @ C_s]])
    zeros = np.zeros(n + 1)
    slip = _complex_modes(A_z, np.concatenate([zeros, -Minv @ e_b]), "slip")  # per unit F
    beta_g = np.zeros(nm, complex)
    beta_g[:n + 1] = slip[2] @ np.concatenate([zeros, -e_b])  # M_s^-1 (M_s e_b ug'') = e_b ug''
    z_rows = np.r_[np.arange(n), nd, nd + 1 + np.arange(n), 2 * nd + 1]
    if n:
        A, b, _ = _floor_phases(M_f, K_f, C_f, m_t)
        stick = _embed(_complex_modes(A[0], b[0], "stick"), np.r_[np.arange(n), nd + 1 + np.arange(n)], nm)
        floor, K, C = np.stack([np.diag(M_f), np.ones(n) @ K_f, np.ones(n) @ C_f]), K_f, C_f
    else:  # a rigid block: the flat slider's inert dummy floor
        A, b, stick = np.zeros((2, 2, 2)), np.zeros((2, 2)), _embed(None, z_rows, nm)
        floor, K, C = np.zeros((3, 1)), np.zeros((1, 1)), np.zeros((1, 1))
    modal = [stick, _embed(slip, z_rows, nm)]
    cv = np.zeros((2, nm), complex)
    cv[SLIP] = modal[SLIP][1][2 * nm - 1]  # vb = 2 Re(V_vb . y)
    return _packed(n, m_b, m_t, A, b, modal, cv, floor, K, C, k_p=float(k_p),
                   beta_g=np.stack([np.zeros((nm, 2)), _pack(beta_g)]))
