"""The geometry of a tip path (``task.path``): the rigid chain's inverse kinematics in position, its reach
and singularities, checked when a robot is read (:func:`path_errors`, located errors).

The chain's links l_1 ... l_n (base to tip) and joint angles q_1 (the hub) ... q_n; the path's coordinates
are the tip (x, y) [m] and, for three joints, the tip's angle Phi = q_1 + q_2 + q_3 [rad]. Position in
closed form: q_2 = +-acos((r^2 - l_1^2 - l_2^2) / (2 l_1 l_2)) (the sign the ``elbow`` branch) for the
point w at distance r from the pivot, w the tip (two links) or the wrist ``p - l_3 (cos Phi, sin Phi)``
(three); ``q_1 = atan2(w_y, w_x) - atan2(l_2 sin q_2, l_1 + l_2 cos q_2)``, ``q_3 = Phi - q_1 - q_2``. The
Jacobian's determinant is ``l_1 l_2 sin q_2`` in both cases. The time derivatives are
:mod:`vdcgraph.control.tip_path`'s.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["GRID", "SINGULAR_MARGIN", "chain_lengths", "inverse_position", "path_errors", "path_problems",
           "segment_points"]

#: Smallest |sin q_2| (the Jacobian's determinant over l_1 l_2) a path may reach: about 5.7 degrees from the
#: stretched or folded arm, where the joint rates for a given tip speed grow as 1 / sin q_2.
SINGULAR_MARGIN = 0.1
GRID = 401  # samples per segment for the reach and singularity checks and the angle branches


def segment_points(points: NDArray[np.float64], k: int, u: NDArray[np.float64]) -> NDArray[np.float64]:
    """Points of the straight segment from waypoint k to k + 1 at parameters u in [0, 1], shape (m, len(u))."""
    a, b = points[k], points[k + 1]
    return a[:, None] + (b - a)[:, None] * u[None, :]


def inverse_position(lengths: NDArray[np.float64], p: NDArray[np.float64], sign: float
                      ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Closed-form joint angles (principal values) for the path coordinates p (shape (m, N)).

    Parameters
    ----------
    lengths : ndarray
        Link lengths [m], base to tip.
    p : ndarray, shape (m, N)
        Tip x, y [m] (and angle [rad] when m = 3).
    sign : float
        +1 (elbow up, q_2 > 0) or -1.

    Returns
    -------
    q : ndarray, shape (m, N)
        Joint angles in (-pi, pi] [rad].
    c2 : ndarray
        cos q_2 before clipping (|c2| > 1: out of reach).
    w : ndarray, shape (2, N)
        The tip (m = 2) or the wrist (m = 3) [m].
    """
    l1, l2 = lengths[0], lengths[1]
    w = p[:2].copy()
    if p.shape[0] == 3:
        w -= lengths[2] * np.array([np.cos(p[2]), np.sin(p[2])])
    c2 = ((w**2).sum(axis=0) - l1**2 - l2**2) / (2 * l1 * l2)
    q2 = sign * np.arccos(np.clip(c2, -1.0, 1.0))
    q1 = np.arctan2(w[1], w[0]) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
    q = [q1, q2]
    if p.shape[0] == 3:
        q.append(p[2] - q1 - q2)
    q = np.angle(np.exp(1j * np.array(q)))  # principal values
    return q, c2, w



def path_problems(lengths: NDArray[np.float64], path: Any) -> list[tuple[int, str]]:
    """What makes ``path`` impossible for the chain: (waypoint index, message) pairs; empty when it is fine."""
    lengths = np.asarray(lengths, dtype=float)
    points = np.array(path.waypoints, dtype=float)
    m = points.shape[1]
    sign = 1.0 if path.elbow == "up" else -1.0
    u = np.linspace(0.0, 1.0, GRID)
    out: list[tuple[int, str]] = []
    l1, l2 = lengths[0], lengths[1]
    _, c2, _ = inverse_position(lengths, points.T, sign)
    for k, c in enumerate(c2):
        if abs(c) > 1.0:
            what = "the tip is" if m == 2 else "the wrist (the tip less l_3 along its angle) is"
            out.append((k, f"is out of reach: {what} {_dist(points[k], lengths)} m from the pivot, "
                           f"the arm reaches {abs(l1 - l2):.6g} to {l1 + l2:.6g} m"))
    if out:
        return out
    for k in range(len(points) - 1):
        pts = segment_points(points, k, u)
        _, c2, _ = inverse_position(lengths, pts, sign)
        sin2 = np.sqrt(np.clip(1.0 - c2**2, 0.0, None))
        j = int(np.argmin(sin2))
        at = ", ".join(f"{v:.4g}" for v in pts[:, j])
        if np.abs(c2).max() > 1.0:
            j = int(np.argmax(np.abs(c2)))
            at = ", ".join(f"{v:.4g}" for v in pts[:, j])
            out.append((k, f"starts a segment to waypoint {k + 1} that leaves the reach at ({at})"))
        elif sin2[j] < SINGULAR_MARGIN:
            out.append((k, f"starts a segment to waypoint {k + 1} that passes through or near a singular "
                           f"configuration (the arm stretched or folded: |sin q_2| = {sin2[j]:.3g} < "
                           f"{SINGULAR_MARGIN}) at ({at})"))
    return out


def _dist(p: NDArray[np.float64], lengths: NDArray[np.float64]) -> str:
    w = p[:2] - (lengths[2] * np.array([np.cos(p[2]), np.sin(p[2])]) if p.size == 3 else 0.0)
    return f"{float(np.hypot(*w)):.6g}"


def chain_lengths(model: Any) -> list[float]:
    """The lengths of the flexible links from the base to the end effector [m]."""
    subs = [model.subsystems[int(i)] for i in model.base_to_tip]
    return [float(s.params.length) for s in subs if s.type_info.behaviour.beam and s.index != model.root]


def path_errors(model: Any) -> list[tuple[str, str]]:
    """Located problems of ``task.path`` as (dotted path, message): the plant, the number of joints, the
    reach and the singularities (module notes). Empty without a path."""
    path = getattr(model.task, "path", None)
    if path is None:
        return []
    if model.plant.model != "large_motion":
        return [("task.path", "needs plant: {model: large_motion} (a tip path turns the frames through large "
                              f"angles; got plant model '{model.plant.model}')")]
    lengths = chain_lengths(model)
    m = len(path.waypoints[0])
    if len(lengths) != m or m not in (2, 3):
        coords = "(x, y)" if m == 2 else "(x, y, angle)"
        return [("task.path.waypoints", f"are {coords}: {m} coordinates need a chain of {m} links (the hub and "
                                        f"{m - 1} joint{'s' if m > 2 else ''}); this chain has {len(lengths)}")]
    return [(f"task.path.waypoints[{k}]", msg) for k, msg in path_problems(np.array(lengths), path)]
