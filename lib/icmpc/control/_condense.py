r"""The per-step prediction matrices of the MPC (the seed's world-frame error model (2.4)) with
few numpy calls: the hot path of :class:`~icmpc.control.MPC`.

:func:`icmpc.models.tracking_error_prediction` gives, along N reference samples,
:math:`\Phi_t = I + S_t` and
:math:`\Gamma_{t,j} = B_j + \Delta t\,[0,\ S_t - S_j]` (j <= t; position rows) with the cumulative sums
:math:`S^a_t = -\Delta t \sum_{l \le t} v_l \sin\theta_l`,
:math:`S^b_t = \Delta t \sum_{l \le t} v_l \cos\theta_l`. Every nonzero entry of
:math:`\Gamma` that depends on the step is the difference of two entries of one vector

.. math::

    X = [\Delta t \cos\theta;\ \Delta t \sin\theta;\ S^a;\ S^b;\ 0],

so :class:`TrackingCondenser` keeps, for a horizon N, the constant entries (:math:`\Delta t`
of the heading rows) in a template and the positions and the two source indices of every
other entry; a step is then one gather-subtract-scatter, not one numpy call per kind of
block. The result equals :func:`~icmpc.models.tracking_error_prediction` to rounding (the
same sums, in the same order)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["TrackingCondenser"]

Array = NDArray[np.float64]


class TrackingCondenser:
    """Prediction matrices of (2.4) for a fixed horizon N and sampling time dt."""

    def __init__(self, N: int, dt: float) -> None:
        self.N, self.dt = int(N), float(dt)
        N = self.N
        t, j = np.tril_indices(N)  # row block t (e_{t+1}), input block j <= t
        ncol = 2 * N

        def flat(row: NDArray[np.int_], col: NDArray[np.int_]) -> NDArray[np.int_]:
            return row * ncol + col

        zero = 4 * N  # the index of X's trailing 0
        # Gamma[3t + 0, 2j] = dt cos(theta_j); Gamma[3t + 1, 2j] = dt sin(theta_j)
        # Gamma[3t + 0, 2j + 1] = Sa_t - Sa_j; Gamma[3t + 1, 2j + 1] = Sb_t - Sb_j
        pos = np.concatenate(
            [
                flat(3 * t, 2 * j),
                flat(3 * t + 1, 2 * j),
                flat(3 * t, 2 * j + 1),
                flat(3 * t + 1, 2 * j + 1),
            ]
        )
        plus = np.concatenate([j, N + j, 2 * N + t, 3 * N + t])
        minus = np.concatenate([np.full_like(j, zero), np.full_like(j, zero), 2 * N + j, 3 * N + j])
        self._pos, self._plus, self._minus = pos, plus, minus
        self._half = 2 * j.shape[0]
        G0 = np.zeros((3 * N, 2 * N))
        G0.reshape(-1)[flat(3 * t + 2, 2 * j + 1)] = self.dt  # heading rows: dt (j <= t)
        self._G0 = G0
        self._X = np.zeros(4 * N + 1)

    def __call__(self, theta_r: Array, v_r: Array) -> tuple[Array, Array]:
        """(S, Gamma): S of shape (N, 2) holds (S^a_t, S^b_t), so that
        :math:`\\Phi_t e_0 = e_0 + e_{0,3} [S^a_t, S^b_t, 0]`; Gamma of shape (3N, 2N)."""
        N, dt = self.N, self.dt
        X = self._X
        dv = dt * v_r
        c, s = np.cos(theta_r), np.sin(theta_r)
        X[:N] = c
        X[N : 2 * N] = s
        X[: 2 * N] *= dt
        np.cumsum(-dv * s, out=X[2 * N : 3 * N])
        np.cumsum(dv * c, out=X[3 * N : 4 * N])
        G = self._G0.copy()
        vals = X[self._plus] - X[self._minus]
        vals[self._half :] *= dt  # dt (S_t - S_j), as (2.4)'s heading column carries dt
        G.reshape(-1)[self._pos] = vals
        S = X[2 * N : 4 * N].reshape(2, N).T.copy()
        return S, G

    def phi(self, S: Array) -> Array:
        r""":math:`\Phi` (3N, 3) from the S of :meth:`__call__`."""
        N = self.N
        Phi = np.zeros((N, 3, 3))
        Phi[:, 0, 0] = Phi[:, 1, 1] = Phi[:, 2, 2] = 1.0
        Phi[:, 0, 2] = S[:, 0]
        Phi[:, 1, 2] = S[:, 1]
        return Phi.reshape(3 * N, 3)
