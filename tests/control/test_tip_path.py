"""The tip-path task (task.path): inverse kinematics with exact derivatives, located refusals, and
robots/two_link_large_path.yaml tracked by the chain law (issue 15: tip error in the plane at most 2 mm
during the move and 1e-5 m 5 s after it)."""

from __future__ import annotations

import types
from pathlib import Path

import numpy as np
import pytest

import vdcgraph
from vdcgraph.control.tip_path import TipPathKinematics, forward_kinematics
from vdcgraph.errors import ConfigError

ROBOTS = Path(__file__).parents[2] / "robots"


def _kinematics(lengths, waypoints, durations, elbow="up"):
    path = types.SimpleNamespace(waypoints=waypoints, durations=durations, approach=1.0, elbow=elbow, start=0.2)
    return TipPathKinematics(np.array(lengths), path)


def _fd_check(kin, t, q, junctions):
    """Each derivative against the central difference of the one below (O(h^2): ~1e-5 relative at 1 ms),
    away from the segment junctions (where the septic's 4th derivative jumps, as in every rest-to-rest)."""
    far = np.all([np.abs(t - tj) > 0.01 for tj in junctions], axis=0) & (t > t[0] + 0.01) & (t < t[-1] - 0.01)
    for d in range(1, q.shape[1]):
        fd = np.gradient(q[:, d - 1], t, axis=1)
        assert np.abs(fd - q[:, d])[:, far].max() <= 1e-4 * np.abs(q[:, d]).max(), d


def test_two_link_ik_derivatives_are_exact():
    """Position: FK(q) = p; rate and acceleration: the closed form q_t = J^-1 p_t, q_tt = J^-1 (p_tt - Jdot q_t)
    written out for the two-link arm; every derivative up to the 5th against finite differences."""
    kin = _kinematics([0.75, 0.6], ((1.2, 0.3), (0.9, 0.7), (0.2, 0.8)), (2.0, 1.5), elbow="down")
    t = np.arange(0.0, 5.0, 1e-3)
    q = kin.joint_jets(t, 5)
    p = kin.point_jets(t, 2)
    on = t >= 1.2
    assert np.abs(forward_kinematics(kin.lengths, q[:, 0], 2) - p[:, 0])[:, on].max() <= 1e-12
    assert (q[1, 0, on] < 0).all()  # the elbow-down branch throughout
    l1, l2 = kin.lengths
    th1, th12 = q[0, 0], q[0, 0] + q[1, 0]
    w1, w12 = q[0, 1], q[0, 1] + q[1, 1]
    Jac = np.array([[-l1 * np.sin(th1) - l2 * np.sin(th12), -l2 * np.sin(th12)],
                    [l1 * np.cos(th1) + l2 * np.cos(th12), l2 * np.cos(th12)]])
    Jdot = np.array([[-l1 * np.cos(th1) * w1 - l2 * np.cos(th12) * w12, -l2 * np.cos(th12) * w12],
                     [-l1 * np.sin(th1) * w1 - l2 * np.sin(th12) * w12, -l2 * np.sin(th12) * w12]])
    Jac, Jdot = np.moveaxis(Jac, 2, 0)[on], np.moveaxis(Jdot, 2, 0)[on]
    rate = np.linalg.solve(Jac, p[:, 1, on].T[:, :, None])[:, :, 0]
    acc = np.linalg.solve(Jac, (p[:, 2, on].T - (Jdot @ q[:, 1, on].T[:, :, None])[:, :, 0])[:, :, None])[:, :, 0]
    assert np.abs(rate - q[:, 1, on].T).max() <= 1e-12 * np.abs(rate).max()
    assert np.abs(acc - q[:, 2, on].T).max() <= 1e-10 * np.abs(acc).max()
    _fd_check(kin, t, q, [kin.path.start, *kin.t_seg])


def test_three_link_ik_with_the_tip_angle():
    """Three links, (x, y, angle): FK reproduces the path (angle included) and the derivatives are exact."""
    kin = _kinematics([0.5, 0.5, 0.3], ((0.9, 0.2, 0.3), (0.4, 0.7, 1.8)), (2.0,))
    t = np.arange(0.0, 4.0, 1e-3)
    q = kin.joint_jets(t, 5)
    on = t >= 1.2
    assert np.abs(forward_kinematics(kin.lengths, q[:, 0], 3) - kin.point_jets(t, 0)[:, 0])[:, on].max() <= 1e-12
    _fd_check(kin, t, q, [kin.path.start, *kin.t_seg])


@pytest.mark.parametrize(("old", "new", "line", "words"), [
    ("[[1.2, 0.3], [0.9, 0.7]]", "[[1.2, 0.3], [1.6, 0.7]]", 53, ["waypoints[1] is out of reach", "1.74642 m"]),
    ("[[1.2, 0.3], [0.9, 0.7]]", "[[0.5, 0.5], [-0.5, -0.5]]", 53, ["waypoints[0] starts a segment", "singular",
                                                                    "at (0, 0)"]),
    ("[[1.2, 0.3], [0.9, 0.7]]", "[[1.2, 0.3], [1.499, 0.0]]", 53, ["singular", "|sin q_2| = 0.073"]),
    ("[[1.2, 0.3], [0.9, 0.7]]", "[[1.2, 0.3, 0], [0.9, 0.7, 1]]", 53, ["(x, y, angle)", "chain of 3 links"]),
    ("durations: [3.0]", "durations: [3.0, 1.0]", 54, ["one duration per segment"]),
    ("durations: [3.0]", "durations: [1e-4]", 54, ["durations[0] must be at least one period"]),
    ("  path:\n", "  joints: {elbow: {type: hold}}\n  path:\n", 50, ["task.joints cannot be given with task.path"]),
    ("model: large_motion", "model: small_motion", 51, ["task.path needs plant: {model: large_motion}"]),
])
def test_bad_paths_are_refused_located(old, new, line, words):
    text = (ROBOTS / "two_link_large_path.yaml").read_text()
    assert old in text
    with pytest.raises(ConfigError) as err:
        vdcgraph.load_robot_text(text.replace(old, new), "p.yaml")
    msg = str(err.value)
    assert msg.startswith(f"p.yaml:{line}:"), msg
    for w in words:
        assert w in msg, msg


def test_two_links_follow_the_line():
    """robots/two_link_large_path.yaml: the tip on a 0.5 m straight line in 3 s after a 1 s approach."""
    model = vdcgraph.load_robot("two_link_large_path")
    r = vdcgraph.simulate(model)
    assert not r.summary["diverged"]
    t, e = r.t, r.series["tip_error"]
    end = model.task.path.end
    assert end == 4.0 and t[-1] >= end + 5.0
    assert e[t <= end].max() <= 2.0e-3, e[t <= end].max()  # measured 3.82e-4 m
    assert e[t >= end + 5.0].max() <= 1.0e-5, e[t >= end + 5.0].max()  # measured 1.0e-10 m
    # The desired tip is on the line while the path runs, and the tip arrives at the last waypoint.
    C = r.controller
    xd, yd = C.desired_tip(C.reference(t))
    on = t >= 1.0
    a, b = np.array([1.2, 0.3]), np.array([0.9, 0.7])
    n = np.array([-(b - a)[1], (b - a)[0]]) / np.hypot(*(b - a))
    assert np.abs((xd[on] - a[0]) * n[0] + (yd[on] - a[1]) * n[1]).max() <= 1e-12
    assert np.hypot(r.series["tip.x"][-1] - 0.9, r.series["tip.y"][-1] - 0.7) <= 1e-5
