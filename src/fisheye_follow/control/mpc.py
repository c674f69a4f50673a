"""Linear time-varying MPC for path and speed tracking, solved with OSQP.

Two layers:

* :class:`LtvMpc` — a generic sparse LTV MPC quadratic program. Decision vector
  ``z = [x_0, ..., x_N, u_0, ..., u_{N-1}]``; cost

      sum_{k=1..N} (x_k - r_k)' Q_k (x_k - r_k) + sum_{k=0..N-1} (u_k - w_k)' R (u_k - w_k)
                                                 + sum_{k=0..N-1} (u_k - u_{k-1})' Rd (u_k - u_{k-1})

  (``Q_k = Q`` for ``k < N``, ``Q_N = Qf``; ``u_{-1}`` is the command given last), subject to
  ``x_0 = x0``, ``x_{k+1} = A_k x_k + B_k u_k + c_k``, input bounds, optional state bounds
  (``k >= 1``) and optional mixed constraints ``lo <= Cx x_k + Cu u_k <= hi`` (``k < N``). The
  sparsity pattern is fixed at construction, so each solve only updates OSQP's vectors and the
  values of ``A``; OSQP is warm started from the previous solution shifted by one step.

* :class:`FollowingMpc` — the vehicle model of the rule-based agent on top of it: the kinematic
  bicycle (rear-axle reference point, :mod:`fisheye_follow.sim.vehicle_dynamics`) in path
  coordinates, linearised around the reference path, with the first-order actuator lag of
  steering and acceleration and the actuator limits of :data:`~fisheye_follow.protocol.ACTUATOR_LIMITS`.

Sign conventions (ISO 8855: x forward, y left, yaw counter-clockwise; the path's curvature is
positive when it turns left):

* ``e_y``   (m): signed lateral offset of the rear axle from the path, **positive left** of the
  path's direction of travel: ``e_y = (p_ego - p_ref) . n_ref`` with ``n_ref = (-sin psi_ref, cos psi_ref)``.
* ``e_psi`` (rad): heading error ``psi_ego - psi_ref``, positive when the ego points
  counter-clockwise (to the left) of the path tangent.
* ``delta`` (rad): actual road-wheel angle, positive left.

Error dynamics (exact Frenet kinematics, then linearised around ``e_y = e_psi = 0`` and the
feed-forward angle ``delta_ff = atan(L kappa)``)::

    e_y'   = v sin(e_psi)                                  ~ v e_psi
    e_psi' = v tan(delta) / L - v kappa cos(e_psi) / (1 - kappa e_y)
                                                           ~ v sec^2(delta_ff) / L (delta - delta_ff) - v kappa^2 e_y
    delta' = (delta_cmd - delta) / tau
    s'     = v,    v' = a,    a' = (a_cmd - a) / tau

So a car left of the path (``e_y > 0``) must point right of it (``e_psi < 0``), i.e. steer below
``delta_ff``: the signs of the model and of the measured errors agree by construction.

The simulator's steering is a *rate-limited* lag, ``delta' = clip((cmd - delta) / tau, +-rate)``;
it is exactly the linear lag as long as ``|cmd - delta| <= rate * tau`` at the start of each
interval, which is therefore imposed as a (mixed) constraint: the model stays exact and the
rate limit is respected.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import osqp
import scipy.linalg
import scipy.sparse as sp

from ..protocol import ACTUATOR_LIMITS, EGO_CAR, ActuatorLimits

_OK_STATUS = {osqp.SolverStatus.OSQP_SOLVED, osqp.SolverStatus.OSQP_SOLVED_INACCURATE}


# =============================================================================== generic LTV MPC
@dataclass
class LtvMpcSolution:
    """Result of one :meth:`LtvMpc.solve`.

    Attributes:
        ok: OSQP reported "solved" (or "solved inaccurate", see ``status``).
        status: OSQP's status string.
        x: predicted states ``(N + 1, n_x)`` (NaN when not ok).
        u: planned inputs ``(N, n_u)`` (NaN when not ok).
        iterations: ADMM iterations.
        solve_time_s: wall time of the OSQP update and solve (s).
    """

    ok: bool
    status: str
    x: np.ndarray
    u: np.ndarray
    iterations: int
    solve_time_s: float


class LtvMpc:
    """A sparse linear time-varying MPC QP with a fixed sparsity pattern (see the module docstring).

    Args:
        n_x, n_u: state and input sizes.
        horizon: number of steps ``N``.
        q, qf, r, rd: diagonals ``(n_x,)``, ``(n_x,)``, ``(n_u,)``, ``(n_u,)`` of the state, terminal
            state, input and input-change weights (all >= 0; ``r + rd > 0`` keeps the QP strictly convex
            in the inputs).
        u_min, u_max: input bounds ``(n_u,)`` (may be +-inf).
        x_min, x_max: optional state bounds ``(n_x,)`` for ``x_1 .. x_N`` (not ``x_0``, so the QP is
            feasible from any measured state).
        mixed: optional ``(Cx (m, n_x), Cu (m, n_u), lo (m,), hi (m,))``: ``lo <= Cx x_k + Cu u_k <= hi``
            for ``k = 0 .. N-1``.
        a_mask, b_mask: boolean ``(n_x, n_x)``, ``(n_x, n_u)``: the entries of ``A_k``, ``B_k`` that may be
            non-zero (default: all). Entries outside the masks must be zero in :meth:`solve`.
        settings: OSQP settings (defaults: no polishing, quiet, warm started).
    """

    def __init__(self, n_x: int, n_u: int, horizon: int, q, qf, r, rd, u_min, u_max, x_min=None, x_max=None,
                 mixed=None, a_mask=None, b_mask=None, **settings):
        if horizon < 1:
            raise ValueError(f"horizon must be >= 1, got {horizon}")
        self.n_x, self.n_u, self.N = int(n_x), int(n_u), int(horizon)
        nx, nu, N = self.n_x, self.n_u, self.N
        self.q = _vec(q, nx, "q")
        self.qf = _vec(qf, nx, "qf")
        self.r = _vec(r, nu, "r")
        self.rd = _vec(rd, nu, "rd")
        if min(self.q.min(), self.qf.min(), self.r.min(), self.rd.min()) < 0:
            raise ValueError("weights must be >= 0")
        self.a_mask = np.ones((nx, nx), bool) if a_mask is None else np.asarray(a_mask, bool)
        self.b_mask = np.ones((nx, nu), bool) if b_mask is None else np.asarray(b_mask, bool)
        self.n_vars = (N + 1) * nx + N * nu
        self._ix = lambda k: k * nx  # first column of x_k
        self._iu = lambda k: (N + 1) * nx + k * nu  # first column of u_k

        # ---------------------------------------------------------------- P (constant)
        diag = np.concatenate([np.zeros(nx)] + [self.q] * (N - 1) + [self.qf] + [self.r + self.rd] * N)
        for k in range(N - 1):  # u_k appears in (u_k - u_{k-1}) and (u_{k+1} - u_k)
            j = self._iu(k)
            diag[j:j + nu] += self.rd
        rows, cols, vals = list(range(self.n_vars)), list(range(self.n_vars)), list(diag)
        for k in range(1, N):
            for i in range(nu):
                if self.rd[i] > 0:
                    rows.append(self._iu(k - 1) + i)
                    cols.append(self._iu(k) + i)
                    vals.append(-self.rd[i])
        P = sp.coo_matrix((2.0 * np.asarray(vals), (rows, cols)), shape=(self.n_vars, self.n_vars))
        P = sp.triu(P, format="csc")

        # ---------------------------------------------------------------- A (pattern fixed)
        ar, ac, av = [], [], []  # rows, cols, initial values of the constraint matrix entries

        def add(r_, c_, v_):
            ar.append(r_)
            ac.append(c_)
            av.append(v_)
            return len(ar) - 1

        row = 0
        for i in range(nx):  # x_0 = x0
            add(row + i, self._ix(0) + i, 1.0)
        row += nx
        a_idx = np.argwhere(self.a_mask)
        b_idx = np.argwhere(self.b_mask)
        self._a_pos = np.zeros((N, len(a_idx)), int)  # positions (in the entry list) of -A_k's entries
        self._b_pos = np.zeros((N, len(b_idx)), int)
        for k in range(N):  # x_{k+1} - A_k x_k - B_k u_k = c_k
            for i in range(nx):
                add(row + i, self._ix(k + 1) + i, 1.0)
            for n, (i, j) in enumerate(a_idx):
                self._a_pos[k, n] = add(row + i, self._ix(k) + j, 0.0)
            for n, (i, j) in enumerate(b_idx):
                self._b_pos[k, n] = add(row + i, self._iu(k) + j, 0.0)
            row += nx
        self._dyn_rows = row
        l_parts, u_parts = [np.zeros(row)], [np.zeros(row)]
        # input bounds
        u_min, u_max = _vec(u_min, nu, "u_min"), _vec(u_max, nu, "u_max")
        for k in range(N):
            for i in range(nu):
                add(row + i, self._iu(k) + i, 1.0)
            row += nu
        l_parts.append(np.tile(u_min, N))
        u_parts.append(np.tile(u_max, N))
        # state bounds (only the components with a finite bound)
        if x_min is not None or x_max is not None:
            lo = np.full(nx, -np.inf) if x_min is None else _vec(x_min, nx, "x_min")
            hi = np.full(nx, np.inf) if x_max is None else _vec(x_max, nx, "x_max")
            comp = np.nonzero(np.isfinite(lo) | np.isfinite(hi))[0]
            for k in range(1, N + 1):
                for n, i in enumerate(comp):
                    add(row + n, self._ix(k) + i, 1.0)
                row += len(comp)
            l_parts.append(np.tile(lo[comp], N))
            u_parts.append(np.tile(hi[comp], N))
        # mixed constraints
        if mixed is not None:
            cx, cu, lo, hi = (np.atleast_2d(np.asarray(mixed[0], float)), np.atleast_2d(np.asarray(mixed[1], float)),
                              np.atleast_1d(np.asarray(mixed[2], float)), np.atleast_1d(np.asarray(mixed[3], float)))
            m = len(lo)
            if cx.shape != (m, nx) or cu.shape != (m, nu) or hi.shape != (m,):
                raise ValueError("mixed constraints: Cx (m, n_x), Cu (m, n_u), lo (m,), hi (m,)")
            for k in range(N):
                for i in range(m):
                    for j in np.nonzero(cx[i])[0]:
                        add(row + i, self._ix(k) + j, cx[i, j])
                    for j in np.nonzero(cu[i])[0]:
                        add(row + i, self._iu(k) + j, cu[i, j])
                row += m
            l_parts.append(np.tile(lo, N))
            u_parts.append(np.tile(hi, N))
        self.n_cons = row
        self._l0, self._u0 = np.concatenate(l_parts), np.concatenate(u_parts)
        self._vals = np.asarray(av, float)
        # CSC with entry ids as data gives the permutation from the entry list to OSQP's order
        ids = sp.coo_matrix((np.arange(1, len(ar) + 1, dtype=float), (ar, ac)), shape=(row, self.n_vars)).tocsc()
        ids.sort_indices()
        self._perm = ids.data.astype(int) - 1
        self._A = sp.csc_matrix((self._vals[self._perm], ids.indices.copy(), ids.indptr.copy()), shape=ids.shape)

        opts = dict(verbose=False, polishing=False, warm_starting=True, eps_abs=1e-4, eps_rel=1e-4, max_iter=4000)
        opts.update(settings)
        self._solver = osqp.OSQP()
        self._solver.setup(P, np.zeros(self.n_vars), self._A, self._l0.copy(), self._u0.copy(), **opts)
        self._last_z: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the warm start."""
        self._last_z = None

    def solve(self, x0, A, B, c, x_ref, u_ref, u_prev) -> LtvMpcSolution:
        """Solve the QP for one step.

        Args:
            x0: initial state ``(n_x,)``.
            A, B, c: dynamics ``(N, n_x, n_x)``, ``(N, n_x, n_u)``, ``(N, n_x)``.
            x_ref: state references ``(N + 1, n_x)`` (row 0 unused).
            u_ref: input references ``(N, n_u)``.
            u_prev: the input given last ``(n_u,)`` (the first input change is measured from it).
        """
        nx, nu, N = self.n_x, self.n_u, self.N
        t0 = time.perf_counter()
        A, B = np.asarray(A, float), np.asarray(B, float)
        c = np.asarray(c, float).reshape(N, nx)
        x_ref = np.asarray(x_ref, float).reshape(N + 1, nx)
        u_ref = np.asarray(u_ref, float).reshape(N, nu)
        u_prev = np.asarray(u_prev, float).reshape(nu)
        x0 = np.asarray(x0, float).reshape(nx)
        # linear cost
        qx = np.zeros((N + 1, nx))
        qx[1:N] = -2.0 * self.q * x_ref[1:N]
        qx[N] = -2.0 * self.qf * x_ref[N]
        qu = -2.0 * self.r * u_ref
        qu[0] -= 2.0 * self.rd * u_prev
        qvec = np.concatenate([qx.ravel(), qu.ravel()])
        # constraint vectors
        lo, hi = self._l0.copy(), self._u0.copy()
        lo[:nx] = hi[:nx] = x0
        lo[nx:self._dyn_rows] = hi[nx:self._dyn_rows] = c.ravel()
        # dynamics values
        vals = self._vals
        vals[self._a_pos] = -A[:, self.a_mask]
        vals[self._b_pos] = -B[:, self.b_mask]
        s = self._solver
        s.update(q=qvec, l=lo, u=hi, Ax=vals[self._perm])
        if self._last_z is not None:  # shift the last solution by one step
            z = self._last_z
            xs = z[:(N + 1) * nx].reshape(N + 1, nx)
            us = z[(N + 1) * nx:].reshape(N, nu)
            xs = np.concatenate([xs[1:], xs[-1:]])
            xs[0] = x0
            us = np.concatenate([us[1:], us[-1:]])
            s.warm_start(x=np.concatenate([xs.ravel(), us.ravel()]))
        res = s.solve(raise_error=False)
        ok = res.info.status_val in _OK_STATUS and res.x is not None and np.all(np.isfinite(res.x))
        dt = time.perf_counter() - t0
        if not ok:
            self._last_z = None
            return LtvMpcSolution(False, str(res.info.status), np.full((N + 1, nx), np.nan),
                                  np.full((N, nu), np.nan), int(res.info.iter), dt)
        z = np.array(res.x, dtype=float)  # a copy: OSQP reuses its buffer
        self._last_z = z
        return LtvMpcSolution(True, str(res.info.status), z[:(N + 1) * nx].reshape(N + 1, nx).copy(),
                              z[(N + 1) * nx:].reshape(N, nu).copy(), int(res.info.iter), dt)


def _vec(v, n: int, what: str) -> np.ndarray:
    a = np.broadcast_to(np.asarray(v, float), (n,)).astype(float)
    if a.shape != (n,):
        raise ValueError(f"{what} must have shape ({n},)")
    return a


def discretise(a_c: np.ndarray, b_c: np.ndarray, c_c: np.ndarray, dt) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of ``x' = A x + B u + c`` (batched).

    ``a_c (N, n, n)``, ``b_c (N, n, m)``, ``c_c (N, n)``, ``dt`` scalar or ``(N,)`` seconds; returns
    ``(A (N, n, n), B (N, n, m), c (N, n))`` from one matrix exponential of the augmented system.
    """
    n_steps, n, m = b_c.shape
    dt = np.broadcast_to(np.asarray(dt, float), (n_steps,))
    aug = np.zeros((n_steps, n + m + 1, n + m + 1))
    aug[:, :n, :n] = a_c
    aug[:, :n, n:n + m] = b_c
    aug[:, :n, n + m] = c_c
    e = scipy.linalg.expm(aug * dt[:, None, None])
    return e[:, :n, :n], e[:, :n, n:n + m], e[:, :n, n + m]


# =============================================================================== the vehicle MPC
#: State order of :class:`FollowingMpc`.
STATE_NAMES = ("e_y_m", "e_psi_rad", "steer_rad", "s_m", "v_mps", "accel_mps2")
#: Input order of :class:`FollowingMpc`.
INPUT_NAMES = ("steer_cmd_rad", "accel_cmd_mps2")
NX, NU = 6, 2
EY, EPSI, DELTA, S, V, ACC = range(NX)
STEER_CMD, ACCEL_CMD = range(NU)


@dataclass(frozen=True)
class MpcWeights:
    """Quadratic weights (cost per unit squared) of :class:`FollowingMpc`.

    Lateral: ``e_y`` (1/m^2), ``e_psi`` (1/rad^2), steering command away from the feed-forward
    ``atan(L kappa)`` (1/rad^2) and its change per step (1/rad^2). Longitudinal: distance (1/m^2)
    and speed (s^2/m^2) away from the planned profile, acceleration command away from the planned
    acceleration and its change per step (s^4/m^2). The terminal state weighs ``terminal`` times a
    stage.
    """

    e_y: float = 6.0
    e_psi: float = 3.0
    steer: float = 1.0
    steer_change: float = 30.0
    s: float = 0.5
    v: float = 1.0
    accel: float = 0.05
    accel_change: float = 0.3
    terminal: float = 5.0


@dataclass(frozen=True)
class MpcConfig:
    """Horizon and model of :class:`FollowingMpc`.

    Attributes:
        dt_s: step of the prediction (s); the horizon is ``horizon * dt_s`` seconds.
        horizon: number of steps.
        wheelbase_m: the ego's wheelbase.
        limits: actuator limits and lag (the steering rate limit becomes the mixed constraint
            ``|steer_cmd - steer| <= rate * tau``; see the module docstring).
        weights: see :class:`MpcWeights`.
    """

    dt_s: float = 0.1
    horizon: int = 20
    wheelbase_m: float = EGO_CAR.wheelbase_m
    limits: ActuatorLimits = ACTUATOR_LIMITS
    weights: MpcWeights = MpcWeights()


@dataclass
class MpcResult:
    """The first command and what the MPC predicted (arrays as in :class:`LtvMpcSolution`)."""

    ok: bool
    status: str
    steer_cmd_rad: float
    accel_cmd_mps2: float
    x: np.ndarray  # (N + 1, 6) in STATE_NAMES order
    u: np.ndarray  # (N, 2) in INPUT_NAMES order
    iterations: int
    solve_time_s: float


class FollowingMpc:
    """Path (lateral) and speed-profile (longitudinal) tracking MPC of the kinematic bicycle.

    States ``(e_y, e_psi, steer, s, v, accel)``, inputs ``(steer_cmd, accel_cmd)``; see the module
    docstring for the model and the signs. Lateral and longitudinal are decoupled in the QP: the
    lateral model is linearised around the *planned* speeds (an LTV model), so one QP solves both.
    """

    def __init__(self, config: MpcConfig = MpcConfig()):
        self.cfg = config
        w, lim, N = config.weights, config.limits, config.horizon
        q = np.array([w.e_y, w.e_psi, 0.0, w.s, w.v, 0.0])
        r = np.array([w.steer, w.accel])
        rd = np.array([w.steer_change, w.accel_change])
        tau = lim.lag_time_constant_s
        a_mask = np.zeros((NX, NX), bool)
        a_mask[np.ix_([EY, EPSI, DELTA], [EY, EPSI, DELTA])] = True
        a_mask[np.ix_([S, V, ACC], [S, V, ACC])] = True
        b_mask = np.zeros((NX, NU), bool)
        b_mask[[EY, EPSI, DELTA], STEER_CMD] = True
        b_mask[[S, V, ACC], ACCEL_CMD] = True
        # |steer_cmd - steer| <= rate * tau keeps the rate-limited lag exactly linear
        cx = np.zeros((1, NX))
        cx[0, DELTA] = -1.0
        cu = np.array([[1.0, 0.0]])
        knee = lim.steer_rate_max_radps * tau if tau > 0 else lim.steer_rate_max_radps * config.dt_s
        self.qp = LtvMpc(NX, NU, N, q, w.terminal * q, r, rd,
                         u_min=[-lim.steer_max_rad, lim.accel_min_mps2], u_max=[lim.steer_max_rad, lim.accel_max_mps2],
                         mixed=(cx, cu, [-knee], [knee]), a_mask=a_mask, b_mask=b_mask)
        # the longitudinal part is time-invariant: discretise it once
        a_lon = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0 / tau]])
        b_lon = np.array([[0.0], [0.0], [1.0 / tau]])
        ad, bd, _ = discretise(a_lon[None], b_lon[None], np.zeros((1, 3)), config.dt_s)
        self._a_lon, self._b_lon = ad[0], bd[0]
        self.solve_times_s: list[float] = []

    def reset(self) -> None:
        self.qp.reset()
        self.solve_times_s = []

    def feedforward_steer(self, kappa) -> np.ndarray:
        """Steering angle (rad) whose circle has curvature ``kappa`` (1/m)."""
        return np.arctan(self.cfg.wheelbase_m * np.asarray(kappa, float))

    def lateral_model(self, v, kappa) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Discrete lateral error model per step (``v (N,)`` m/s, ``kappa (N,)`` 1/m).

        Returns ``(A (N, 3, 3), B (N, 3, 1), c (N, 3))`` for the states ``(e_y, e_psi, steer)``.
        """
        v = np.asarray(v, float)
        kappa = np.asarray(kappa, float)
        n = len(v)
        L, tau = self.cfg.wheelbase_m, self.cfg.limits.lag_time_constant_s
        d_ff = self.feedforward_steer(kappa)
        gain = v / (L * np.cos(d_ff) ** 2)  # d(e_psi')/d(steer) at the feed-forward angle
        a = np.zeros((n, 3, 3))
        a[:, 0, 1] = v
        a[:, 1, 0] = -v * kappa * kappa
        a[:, 1, 2] = gain
        a[:, 2, 2] = -1.0 / tau
        b = np.zeros((n, 3, 1))
        b[:, 2, 0] = 1.0 / tau
        c = np.zeros((n, 3))
        c[:, 1] = -gain * d_ff
        return discretise(a, b, c, self.cfg.dt_s)

    def solve(self, x0, kappa, v_lin, s_ref, v_ref, a_ref, u_prev) -> MpcResult:
        """One MPC step.

        Args:
            x0: ``(e_y, e_psi, steer, s, v, accel)`` now (m, rad, rad, m, m/s, m/s^2); ``s`` is usually 0.
            kappa: reference path curvature ``(N,)`` (1/m) where the ego is planned to be at each step.
            v_lin: speeds ``(N,)`` (m/s) the lateral model is linearised at (the planned speeds).
            s_ref, v_ref: planned distance (m) and speed (m/s) ``(N + 1,)`` at the step times
                (index 0 = now, unused).
            a_ref: planned acceleration ``(N,)`` (m/s^2) over each step.
            u_prev: ``(steer_cmd, accel_cmd)`` given last.
        """
        N = self.cfg.horizon
        kappa = np.asarray(kappa, float).reshape(N)
        A = np.zeros((N, NX, NX))
        B = np.zeros((N, NX, NU))
        c = np.zeros((N, NX))
        al, bl, cl = self.lateral_model(np.asarray(v_lin, float).reshape(N), kappa)
        A[:, :3, :3] = al
        B[:, :3, :1] = bl
        c[:, :3] = cl
        A[:, 3:, 3:] = self._a_lon
        B[:, 3:, 1:] = self._b_lon
        x_ref = np.zeros((N + 1, NX))
        x_ref[:, S] = s_ref
        x_ref[:, V] = v_ref
        u_ref = np.stack([self.feedforward_steer(kappa), np.asarray(a_ref, float).reshape(N)], axis=1)
        sol = self.qp.solve(x0, A, B, c, x_ref, u_ref, u_prev)
        self.solve_times_s.append(sol.solve_time_s)
        if not sol.ok:
            return MpcResult(False, sol.status, math.nan, math.nan, sol.x, sol.u, sol.iterations, sol.solve_time_s)
        lim = self.cfg.limits  # OSQP meets the bounds to its tolerance: clip the command exactly
        steer = float(np.clip(sol.u[0, STEER_CMD], -lim.steer_max_rad, lim.steer_max_rad))
        accel = float(np.clip(sol.u[0, ACCEL_CMD], lim.accel_min_mps2, lim.accel_max_mps2))
        return MpcResult(True, sol.status, steer, accel, sol.x, sol.u, sol.iterations, sol.solve_time_s)
