"""The cut-flow audit of a large-motion run (issue 15's Audit item; docs/theory.md section 6b).

What it checks, from the controller's own logged values (no plant internals):

``cut.<i>``  every inner cut of the chain law (:mod:`vdcgraph.control.large_chain`), from both sides: link i's
             tip in its frame A and link i+1's base in frame B, joined by the joint angle ``cut<i>.U``. The
             required wrenches agree (``F_rA = U F_rB``), the required translation velocities and the velocity
             errors agree (``U^T dV_A = dV_B``), and the virtual power ``p = (V_r - V) . (F_r - F)`` agrees:
             ``p_A + (dV_B,w - dV_A,w) F_w = p_B`` for any actual wrench with ``F_A = U F_B`` (Newton's third
             law across the massless joint), the rotation rows' difference being the joint's own rate error.
             Checked with the required wrench (the part of p the law writes), integrated over the run,
             relative to the gross flow.
``hub.law``  the hub's law identity ``m_B - m_Br = k_mB LP(omega_r - omega)`` with the velocity error
             recomputed from the measured hub angle (backward differences (38), the damper's low-passes).
``outer.hub`` the hub port's net energy into the nu's, ``(omega_r - omega)(m_Br - m_B)``, over its gross flow.

What it does not check (yet): the subsystems' budgets, the sum of nu and the actual wrench's part of each
cut's flow need the plant's internal cut wrenches in large motion, which
:mod:`vdcgraph.plant.large_motion` does not expose; the report says so (``meta["scope"]``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from vdcgraph.errors import ConfigError, Location

__all__ = ["SCOPE", "audit_large_motion"]

#: The label of a large-motion audit (printed first by ``vdcgraph audit``).
SCOPE = ("cut-flow audit (large motion): each inner cut from both sides, the hub law and the hub port; the "
         "budgets, the sum of nu and the actual wrench's part of the cut flows are not audited (the large-motion "
         "plant does not expose its internal cut wrenches)")


def _rows(S: dict[str, np.ndarray], i: int, side: str, what: str) -> np.ndarray:
    from vdcgraph.control.large_chain import CUT_ROWS

    return np.column_stack([S[f"cut{i}.{side}.{what}_{r}"] for r in CUT_ROWS])


def _to_b(v: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Frame A's (x, y, w) rows in frame B, turned by the joint angle q [rad] (translation rows: U^T)."""
    c, s = np.cos(q), np.sin(q)
    return np.column_stack([c * v[:, 0] + s * v[:, 1], -s * v[:, 0] + c * v[:, 1], v[:, 2]])


def audit_large_motion(model: Any, duration: float | None = None) -> Any:
    """Simulate a large-motion robot and audit its cut flows (module docstring). Returns an
    :class:`~vdcgraph.analysis.audit.AuditReport` whose ``meta["scope"]`` is :data:`SCOPE`."""
    from vdcgraph import control
    from vdcgraph.analysis.audit import TOLERANCES, AuditReport, Check, _named, _verdict, _worst
    from vdcgraph.analysis.audit_graph import _Replay
    from vdcgraph.simulation import simulate

    T = float(model.simulation.duration if duration is None else duration)
    C = control.build(model)
    src = getattr(C, "source", C)
    src = getattr(src, "inner", src)
    gain = getattr(src, "k_mB", None)
    if gain is None:
        raise ConfigError(f"the large-motion audit needs the large-motion VDC law's hub damper (got "
                          f"{type(src).__name__})", Location(str(model.source_path)), "controller")
    pole = getattr(src, "hub_pole", getattr(src, "base_pole", None))
    order = int(getattr(src, "hub_order", getattr(src, "base_order", 0)))
    result = simulate(model, duration=T, controller=C)
    S, h = result.series, float(model.simulation.dt)
    if result.t.size < 5:
        raise ConfigError(f"the run is too short to audit ({result.t.size} samples; need 5)")
    checks: list[Check] = []

    # ---- the hub: its law's identity and its port's flow
    rate = S["omega_r"] if "omega_r" in S else S["ydp_r0"]
    e = _Replay()("hub", 0, h, rate, S["hub.phi"], 1.0, pole, order)
    d = S["m_B"] - S["m_Br"]
    mag = float(np.abs(d).max()) or 1e-300
    law = float(np.abs(d - gain * e).max() / mag)
    checks.append(_named(Check("hub.law", "outer", "hub", _verdict(law, TOLERANCES["base_law"]), law,
                               TOLERANCES["base_law"],
                               f"m_B - m_Br equals k_mB LP(omega_r - omega) (the velocity error recomputed from the "
                               f"measured hub angle) to {law:.3g} of its largest value {mag:.3g} N m.",
                               {"scale_Nm": mag}), "unexplained"))
    omega = np.concatenate([[0.0], np.diff(S["hub.phi"]) / h])
    c = ((rate - omega) * (-d))[:-1] * h
    gross, net = float(np.abs(c).sum()), float(c.sum())
    ratio = net / gross if gross > 0 else 0.0
    v = _verdict(ratio, TOLERANCES["outer"])
    cause = "unexplained"
    reason = f"the hub port puts {net:.3g} J into the nu's = {100 * ratio:.3g} % of its gross flow {gross:.3g} J."
    if v != "pass" and pole is not None and gain > 0 and checks[-1].verdict == "pass":
        v, cause = "warn", "sampled damper not passive"
        reason += " The hub damper acts through low-passes on sampled velocity errors: not passive at every instant."
    checks.append(_named(Check("outer.hub", "outer", "hub", v, ratio, TOLERANCES["outer"], reason,
                               {"net_J": net, "gross_J": gross, "scale_J": gross}), cause))

    # ---- every inner cut from both sides
    cuts = sorted(int(k[3:-2]) for k in S if k.startswith("cut") and k.endswith(".U"))
    F_all = [np.abs(_rows(S, i, "B", "F_r")).max(axis=0) for i in cuts]
    fscale = np.maximum(np.max(F_all, axis=0), 1e-300) if cuts else np.ones(3)
    for i in cuts:
        q = S[f"cut{i}.U"]
        FA, FB = _rows(S, i, "A", "F_r"), _rows(S, i, "B", "F_r")
        VrA, VrB = _rows(S, i, "A", "V_r"), _rows(S, i, "B", "V_r")
        dA, dB = VrA - _rows(S, i, "A", "V"), VrB - _rows(S, i, "B", "V")
        wr = float((np.abs(_to_b(FA, q) - FB).max(axis=0) / fscale).max())
        vscale = max(float(np.abs(VrB[:, :2]).max()), 1e-300)
        vr = float(np.abs(_to_b(VrA, q) - VrB)[:, :2].max() / vscale)
        escale = max(float(np.abs(dB[:, :2]).max()), 1e-300)
        ve = float(np.abs(_to_b(dA, q) - dB)[:, :2].max() / escale)
        pA, pB = (dA * FA).sum(axis=1), (dB * FB).sum(axis=1)
        joint = (dB[:, 2] - dA[:, 2]) * FB[:, 2]
        dW = np.cumsum((pA + joint - pB)[:-1] * h)
        scale = float(np.abs(pB[:-1]).sum() * h) or 1e-300
        pw = float(np.abs(dW).max() / scale)
        verdict = _worst([_verdict(wr, TOLERANCES["cut_wrench"]), _verdict(max(vr, ve), TOLERANCES["cut_velocity"]),
                          _verdict(pw, TOLERANCES["cut_power"])])
        reason = (f"cut {i} (joint angle U) from both sides: required wrenches F_rA = U F_rB to {100 * wr:.3g} % of the "
                  f"wrench scale, required translation velocities to {100 * vr:.3g} %, velocity errors U^T dV_A = dV_B "
                  f"to {100 * ve:.3g} % of their largest ({escale:.3g} m/s); the required wrench's virtual power "
                  f"p_A + joint term = p_B to {100 * pw:.3g} % of its gross flow {scale:.3g} J (the actual wrench's "
                  "part is equal on both sides by Newton's third law across the joint, not measured here).")
        checks.append(_named(Check(f"cut.{i}", "cut", f"cut{i}", verdict, max(wr, vr, ve, pw), TOLERANCES["cut_wrench"],
                                   reason, {"wrench_rel": wr, "velocity_rel": vr, "velocity_error_rel": ve,
                                            "power_rel": pw, "scale_J": scale}),
                             "time discretization" if ve > max(wr, vr) else "unexplained"))
    meta = {"robot_name": model.name, "source": model.source_path, "robot_sha256": model.source_hash,
            "duration": float(result.t[-1]), "dt": h, "diverged": result.diverged, "scope": SCOPE,
            "not_audited": "budgets, outer end effector, sum of nu: the large-motion plant's internal cut wrenches "
                           f"are not exposed ({model.source_path}: plant.model: large_motion)",
            "propagation": model.controller.propagation}
    if result.diverged:
        checks.append(Check("run.diverged", "global", "run", "fail", float(result.summary["diverged_at"]), {},
                            f"the run diverged at t = {result.summary['diverged_at']:.4g} s"))
    return AuditReport(robot=model.name, meta=meta, checks=checks, series={"t": result.t})
