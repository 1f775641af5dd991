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


@pytest.mark.slow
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


# ------------------------------------------------------------------ a chain of three links (not a bundled robot)
_WRIST = """  wrist:
    type: revolute_joint
    k_q: 0.02            # [N m s/rad]  both joints: at 0.5 the small-motion model is unstable (1.0118, 6 Hz)
    lambda_q: 5.0
    damper: {type: filtered, order: 4, cutoff: 10.0}
  link3:
    type: flexible_link
    rho: 0.95
    EI: 500
    length: 0.5
    sections: 50
    k_v: 0
  tip:
    type: end_effector"""


def _three_links(task: str | None = None) -> str:
    """Three 0.5 m System I links on a pivot, an elbow and a wrist; the tip (x, y, angle) on a line."""
    text = (ROBOTS / "two_link_large_path.yaml").read_text()
    for old, new in (("length: 0.75", "length: 0.5"), ("k_q: 0.5 ", "k_q: 0.02 "),
                     ("  tip:\n    type: end_effector", _WRIST),
                     ("  - [link2.T, tip.B]", "  - [link2.T, wrist.B]\n  - [wrist.T, link3.B]\n  - [link3.T, tip.B]"),
                     ("waypoints: [[1.2, 0.3], [0.9, 0.7]]", "waypoints: [[1.3, 0.3, 0.3], [1.0, 0.7, 1.0]]"),
                     ("approach: 1.0 ", "approach: 1.5 "), ("durations: [3.0]", "durations: [2.0]")):
        assert old in text, old
        text = text.replace(old, new)
    if task is not None:
        i, j = text.index("task:"), text.index("controller:")
        text = text[:i] + task + "\n" + text[j:]
    return text


@pytest.mark.slow
def test_three_links_follow_a_line_with_the_tip_angle():
    """The chain law is general: three links, the tip along a 0.5 m line while turning by 0.7 rad."""
    model = vdcgraph.load_robot_text(_three_links(), "three.yaml")
    end = model.task.path.end
    r = vdcgraph.simulate(model.with_overrides(simulation={"duration": end + 0.5}))
    assert not r.summary["diverged"]
    t, e, S = r.t, r.series["tip_error"], r.series
    assert e[t <= end].max() <= 1.0e-3, e[t <= end].max()  # measured 1.77e-4 m
    assert e[-1] <= 1.0e-4, e[-1]  # measured 4.2e-5 m 0.5 s after (the joints' k_q = 0.02: slow to settle)
    angle = S["hub.phi"] + S["elbow.q"] + S["wrist.q"] + S["link1.ypl"] + S["link2.ypl"] + S["link3.ypl"]
    assert abs(angle[-1] - 1.0) <= 1.0e-4 and abs(S["tip.angle"][-1] - angle[-1]) <= 1e-9  # measured 3.8e-5 rad


def test_three_links_small_motion_limit_equals_the_linear_controller():
    """At 1e-3 of a joint move the three-link chain law's commands are today's linear controller's."""
    task = """task:
  end_effector: tip
  trajectory: {type: rest_to_rest, distance: 3.0e-3, duration: 2.0, start: 0.0}
  joints:
    elbow: {type: rest_to_rest, distance: 1.0e-3, duration: 2.0, start: 0.0}
    wrist: {type: rest_to_rest, distance: 1.0e-3, duration: 2.0, start: 0.0}
"""
    from vdcgraph.control import build_controller

    model = vdcgraph.load_robot_text(_three_links(task), "three.yaml").with_overrides(simulation={"duration": 2.5})
    big = vdcgraph.simulate(model)
    lin = build_controller(model.with_overrides(plant={"model": "small_motion"}))
    S = big.series
    cols, y, slope = [], 0.0 * S["hub.phi"], S["hub.phi"]  # each link's ends to first order, base to tip
    for i, q in enumerate((None, S["elbow.q"], S["wrist.q"]), start=1):
        slope = slope if q is None else slope + q
        tip_y, tip_slope = y + 0.5 * slope + S[f"link{i}.yl"], slope + S[f"link{i}.ypl"]
        cols += [y, slope, tip_y, tip_slope]
        y, slope = tip_y, tip_slope
    Y = np.column_stack(cols + [S["elbow.q"], S["wrist.q"]])
    ref = lin.reference(big.t)
    s = lin.initial_state(Y[0])
    u = np.zeros(3)
    cmd = np.zeros((big.t.size, 3))
    for k in range(big.t.size):
        lin.step(s, Y[k], ref[k], u)
        cmd[k] = u
    for i, name in enumerate(("m_B", "elbow.tau", "wrist.tau")):
        peak = np.abs(big[name]).max()
        assert peak > 1e-5, name  # real commands
        assert np.abs(big[name] - cmd[:, i]).max() <= 1e-6 * peak, name  # measured 3.6e-7, 3.1e-7, 6.9e-7
