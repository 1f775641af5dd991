"""A tip path in the plane, turned into joint trajectories by the rigid chain's inverse kinematics.

The task (``task.path``, :class:`vdcgraph.description.sections.TipPath`): from the straight arm at rest, a
joint-space septic move of ``approach`` seconds to the configuration that puts the tip on the first
waypoint, then straight segments between the waypoints, each a septic rest-to-rest move. The path's
coordinates p are the tip position (x, y) [m] and, for a chain of three joints, the tip angle Phi [rad]
(the rigid arm's: the sum of the joint angles). The forward kinematics of the rigid chain, link lengths
l_i, joint angles q_1 (the hub) ... q_n, Theta_i = q_1 + ... + q_i:

    x = sum_i l_i cos(Theta_i),   y = sum_i l_i sin(Theta_i),   Phi = Theta_n.

Position: closed form (two links: the law of cosines, q_2 = +-acos((r^2 - l_1^2 - l_2^2) / (2 l_1 l_2)),
the sign the ``elbow`` branch; three links with the angle: the same for the wrist point p - l_3 e(Phi)).
Time derivatives, order by order: the k-th derivative of p = FK(q) is ``J(q) q^(k) + R_k(q, ..., q^(k-1))``
(J the Jacobian; R_1 = 0, R_2 = Jdot q_t, ...), so

    q^(k) = J(q)^-1 (p^(k) - R_k),

with R_k the k-th jet entry of FK evaluated on the jets with q^(k) set to zero (sin and cos of the Theta
jets by :func:`vdcgraph.control.large_chain.sin_cos_jets`): exact derivatives to any order, the chain law
needs 2K + 1. The Jacobian's determinant is ``l_1 l_2 sin q_2`` in both cases: the path is refused where
``|sin q_2| < SINGULAR_MARGIN`` (arm stretched or folded) or out of reach (:func:`path_errors`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vdcgraph.control.large_chain import sin_cos_jets
from vdcgraph.control.trajectory import septic_jet
from vdcgraph.description.path_geometry import GRID, inverse_position, segment_points

__all__ = ["TipPathKinematics", "forward_kinematics"]


def forward_kinematics(lengths: NDArray[np.float64], q: NDArray[np.float64], m: int) -> NDArray[np.float64]:
    """The rigid chain's tip (x, y[, Phi]) [m, rad] at joint angles q (shape (n, ...)); m = 2 or 3."""
    th = np.cumsum(q, axis=0)
    L = np.asarray(lengths).reshape((-1,) + (1,) * (q.ndim - 1))
    out = [(L * np.cos(th)).sum(axis=0), (L * np.sin(th)).sum(axis=0)]
    if m == 3:
        out.append(th[-1])
    return np.array(out)


def _jacobian(lengths: NDArray[np.float64], q: NDArray[np.float64], m: int) -> NDArray[np.float64]:
    """d(x, y[, Phi]) / dq at q (shape (n, N)): shape (N, m, n)."""
    th = np.cumsum(q, axis=0)
    L = np.asarray(lengths)[:, None]
    sx = np.cumsum((L * np.sin(th))[::-1], axis=0)[::-1]  # sum over i >= j of l_i sin(Theta_i)
    cx = np.cumsum((L * np.cos(th))[::-1], axis=0)[::-1]
    rows = [-sx, cx] + ([np.ones_like(sx)] if m == 3 else [])
    return np.transpose(np.array(rows), (2, 0, 1))


@dataclass
class TipPathKinematics:
    """Joint trajectories of a chain following a :class:`~vdcgraph.description.sections.TipPath` (module notes).

    Attributes
    ----------
    lengths : ndarray
        The links' lengths l_1 ... l_n [m], base to tip.
    path : TipPath
        The task.
    """

    lengths: NDArray[np.float64]
    path: Any
    q_start: NDArray[np.float64] = field(init=False)

    def __post_init__(self) -> None:
        self.lengths = np.asarray(self.lengths, dtype=float)
        self.points = np.array(self.path.waypoints, dtype=float)  # (waypoints, m)
        self.m = self.points.shape[1]
        self.sign = 1.0 if self.path.elbow == "up" else -1.0
        self.t0 = self.path.start + self.path.approach  # the path starts
        self.t_seg = self.t0 + np.concatenate([[0.0], np.cumsum(self.path.durations)])
        self.q_start = inverse_position(self.lengths, self.points[0][:, None], self.sign)[0][:, 0]
        # The angle branches along every segment: continuous from q_start, sampled on a grid of the
        # segment's parameter u (the straight line is the path whatever the septic timing).
        self._u = np.linspace(0.0, 1.0, GRID)
        self._branch = []
        prev = self.q_start
        for k in range(len(self.points) - 1):
            q, _, _ = inverse_position(self.lengths, segment_points(self.points, k, self._u), self.sign)
            q = np.unwrap(np.concatenate([prev[:, None], q], axis=1), axis=1)[:, 1:]
            self._branch.append(q)
            prev = q[:, -1]

    def point_jets(self, t: NDArray[np.float64], order: int) -> NDArray[np.float64]:
        """The path's coordinates and their time derivatives, shape (m, order + 1, len(t)) [m, rad, /s^k]."""
        t = np.asarray(t, dtype=float)
        out = np.zeros((self.m, order + 1, t.size))
        out[:, 0] = self.points[0][:, None]
        for k, d in enumerate(self.path.durations):
            s = septic_jet(t, self.t_seg[k], d, order)
            out += (self.points[k + 1] - self.points[k])[:, None, None] * s[None]
        return out

    def joint_jets(self, t: NDArray[np.float64], order: int) -> NDArray[np.float64]:
        """Desired joint angles (the hub first) and their time derivatives, shape (n, order + 1, len(t))."""
        t = np.asarray(t, dtype=float)
        n = self.lengths.size
        q = np.zeros((n, order + 1, t.size))
        before = t < self.t0
        q[:, :, before] = self.q_start[:, None, None] * septic_jet(t[before], self.path.start,
                                                                   self.path.approach, order)[None]
        on = ~before
        if on.any():
            q[:, :, on] = self._on_path(t[on], order)
        return q

    def _on_path(self, t: NDArray[np.float64], order: int) -> NDArray[np.float64]:
        p = self.point_jets(t, order)
        q0, _, _ = inverse_position(self.lengths, p[:, 0], self.sign)
        # The branch: the principal value shifted by the multiple of 2 pi nearest the segment's grid.
        k = np.clip(np.searchsorted(self.t_seg, t, side="right") - 1, 0, len(self._branch) - 1)
        u = np.clip((t - self.t_seg[k]) / np.asarray(self.path.durations)[k], 0.0, 1.0)
        tau = np.zeros_like(u)
        inside = (u > 0) & (u < 1)
        tau[inside] = septic_jet(u[inside], 0.0, 1.0, 0)[0]
        tau[u >= 1] = 1.0
        near = np.zeros_like(q0)
        for seg in np.unique(k):
            on = k == seg
            for i in range(q0.shape[0]):
                near[i, on] = np.interp(tau[on], self._u, self._branch[seg][i])
        q0 = q0 + 2 * np.pi * np.round((near - q0) / (2 * np.pi))
        n, J = q0.shape[0], order + 1
        q = np.zeros((n, J, t.size))
        q[:, 0] = q0
        jac = _jacobian(self.lengths, q0, self.m)
        for k_ in range(1, J):
            th = np.cumsum(q[:, : k_ + 1], axis=0)  # jets with q^(k) = 0
            s, c = sin_cos_jets(np.moveaxis(th, 1, 0))  # (k+1, n, N)
            L = self.lengths[:, None]
            R = [(L * c[k_]).sum(axis=0), (L * s[k_]).sum(axis=0)] + ([th[-1, k_]] if self.m == 3 else [])
            r = p[:, k_] - np.array(R)
            q[:, k_] = np.linalg.solve(jac, r.T[:, :, None])[:, :, 0].T
        return q
