"""What a run keeps for the power-flow audit, and the flows computed from it (issue 6, items 1-2).

Recording (:class:`AuditRecorder`, a ``simulate`` observer): at every sample k the plant's true modal
state ``x_k = [q, qd]``, the command ``u_k`` held over ``[t_k, t_k+1)`` and the controller's required field
of the link, projected onto the plant's Hermite space (nodal values and slopes ``z_r(k)`` at the plant's
mesh nodes). That is all the audit needs: the controller's log adds its own view of the required port
values (``y_r0 ... ydp_rl``).

One consistent discretization (docs/theory.md section 1-2, issue 6 item 2). Everything of the link is evaluated in
the plant's Hermite space with its mass and stiffness matrices M, K and its full set of modes (also the
ones a truncated plant drops):

* ``e = z_r - z``, ``ed = zd_r - zd`` and ``nu = 1/2 ed^T M ed + 1/2 e^T K e`` (in modal coordinates,
  where the rigid modes carry no strain energy exactly);
* the field's generalized force ``R = M zdd_r + K z_r`` (``zd_r``, ``zdd_r``: centred differences of the
  samples). Its base rows are the wrench the field needs at B (``F_Br`` as the link sees it), minus its
  tip rows the wrench at T (``F_Tr``), the rest is the *interior residual*: zero for a field that is a beam
  solution on this mesh, O(dx) for the paper's march;
* then exactly ``d nu/dt = p_B - p_T + ed^T R_int + ed^T D zd`` (D: the plant's modal damping), and for a
  truncated plant a further ``- ed_nr . b_nr u`` (the work ``u`` would do on the modes the plant drops).

Flows are integrated over each hold interval [t_k, t_k+1] *exactly* on the plant side: the plant's
velocity is not smooth at the scale dT (the held command kicks the kHz modes), so its products with the
smooth required quantities use the exact displacement increment and the exact mean displacement of the
interval (closed form per mode), never a sampled velocity. The required quantities are interpolated
linearly inside an interval (Simpson is then exact).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vdcgraph.plant.modal import modes as _modes

__all__ = ["AuditData", "AuditRecorder", "Flows", "compute_flows", "field_projector"]

Array = NDArray[np.float64]


def _source(controller: Any) -> Any:
    return getattr(controller, "source", controller)


def field_projector(controller: Any, plant: Any, link: int = 0) -> Any:
    """A function ``(k, s, ref_k) -> z_r`` giving the controller's required field of a link as the plant's
    local Hermite DOFs ``(w_0, th_0, ..., w_n, th_n)`` after sample k.

    * Series: the series evaluated at the plant's nodes, value and slope, from the jet filters' states of
      the tip signals plus the reference row (exact: no interpolation).
    * Marching: the stored field ``Y1`` at the N + 1 march nodes, through a not-a-knot cubic spline (values
      and slopes at the plant nodes; O(dx^4), far below the march's own O(dx)).
    """
    src = _source(controller)
    if not hasattr(src, "links"):
        raise NotImplementedError(f"the audit knows the graph solver's required fields, not {type(src).__name__}")
    ln = src.links[link]
    mesh = plant.assembly.links[link]
    xn = np.linspace(0.0, mesh.length, mesh.n_elements + 1)
    nz = 2 * xn.size
    if src.method == "series":
        from vdcgraph.control.series import series_field_operator

        m = src.J
        Pm = np.zeros((nz, 4 * m))
        Pm[0::2] = series_field_operator(src.K, ln.rho, ln.EI, ln.length, xn, 0)
        Pm[1::2] = series_field_operator(src.K, ln.rho, ln.EI, ln.length, xn, 1)
        blk = src.blocks["jets"]

        def project(k: int, s: Array, ref: Array) -> Array:
            J = s[blk].reshape(-1, m)[:4].copy()  # the tip signals' jets (then the joints')
            J[0] += ref[:m]
            return Pm @ J.reshape(-1)

        return project
    from scipy.interpolate import CubicSpline

    xc = np.linspace(0.0, ln.length, ln.N + 1)
    cs = CubicSpline(xc, np.eye(xc.size), axis=0, bc_type="not-a-knot")
    Pm = np.zeros((nz, xc.size))
    Pm[0::2] = cs(xn)
    Pm[1::2] = cs(xn, 1)
    blk = src.blocks[f"{ln.name}.Y1"]

    def project_march(k: int, s: Array, ref: Array) -> Array:
        return Pm @ s[blk]

    return project_march


@dataclass
class AuditData:
    """The samples a run keeps for the audit (see the module docstring)."""

    dt: float
    t: Array
    x: Array  # (n, 2 n_modes) plant modal state at t_k
    u: Array  # (n, n_u) command held over [t_k, t_k+1)
    zr: Array  # (n, n_dof) required field of the link, local Hermite DOFs
    log: dict[str, Array] = field(default_factory=dict)  # controller log (and measured) series


class AuditRecorder:
    """``simulate`` observer that keeps :class:`AuditData` (about 1 kB per sample)."""

    def __init__(self, model: Any, plant: Any, controller: Any, duration: float) -> None:
        self.plant = plant
        self.controller = controller
        dt = float(model.simulation.dt)
        n = int(np.floor(duration / dt + 1e-9)) + 1
        self._ref = controller.reference(np.arange(n) * dt)
        self._project = field_projector(controller, plant)
        nz = 2 * (plant.assembly.links[0].n_elements + 1)
        self._x = np.zeros((n, plant.n_state))
        self._u = np.zeros((n, len(plant.input_names)))
        self._zr = np.zeros((n, nz))
        self._n = 0
        self.dt = dt

    def __call__(self, k: int, x: Array, s: Array, y: Array, u: Array) -> None:
        self._x[k] = x
        self._u[k] = u
        self._zr[k] = self._project(k, s, self._ref[k])
        self._n = k + 1

    def data(self, result: Any) -> AuditData:
        n = min(self._n, result.t.size)
        return AuditData(dt=self.dt, t=result.t[:n].copy(), x=self._x[:n], u=self._u[:n], zr=self._zr[:n],
                         log={k: np.asarray(v[:n]) for k, v in result.series.items()})


@dataclass
class Flows:
    """Per-sample and per-interval quantities of one single-link run, on samples ``k = 1 .. n-2``.

    Energies ``W_*`` are per hold interval (length n_s - 1) [J]; port values per sample [SI]. Sides:
    ``act`` = the base actuator's view (controller log, held), ``link`` = the link's view (its field),
    ``tip`` = the end effector's view (controller log).
    """

    t: Array
    dt: float
    nu: Array
    nu_truncated: Array  # the part of nu in modes the plant does not retain
    W: dict[str, Array]
    ports: dict[str, dict[str, Array]]
    info: dict[str, Any]


def _mean_disp(q0: Array, qd0: Array, q1: Array, qd1: Array, bu: Array, w: Array, zeta: Array,
               h: float) -> Array:
    """Exact mean over the interval of ``q(tau) - q0`` for each mode under the held input (closed form)."""
    out = np.empty_like(q0)
    flex = w > 0.0
    wf = w[flex]
    # q'' + 2 zeta w q' + w^2 q = bu integrated over the interval gives  w^2 int q = h bu - dqd - 2 zeta w dq.
    integral = (h * bu[:, flex] - (qd1 - qd0)[:, flex] - 2.0 * zeta[flex] * wf * (q1 - q0)[:, flex]) / wf**2
    out[:, flex] = integral / h - q0[:, flex]
    out[:, ~flex] = 0.5 * h * qd0[:, ~flex] + h * h / 6.0 * bu[:, ~flex]
    return out


def _vr_correction(Vr_view: Array, Vr_field: Array, Fr: Array, u: Array, h: float) -> Array:
    """Change of int (V_r - V) . (F_r - F) when a side uses its own required velocity instead of the field's
    (``work`` uses the field's): int (V_r,view - V_r,field) . (F_r - u), linear V_r and F_r, held u."""
    dv = Vr_view - Vr_field
    a0, a1, g0, g1 = dv[:-1], dv[1:], Fr[:-1], Fr[1:]
    smooth = h / 6.0 * np.sum(2 * a0 * g0 + a0 * g1 + a1 * g0 + 2 * a1 * g1, axis=1)
    return smooth - h / 2.0 * np.sum((a0 + a1) * u[:-1], axis=1)


def compute_flows(model: Any, plant: Any, controller: Any, data: AuditData) -> Flows:
    """The flows, budgets and port values of a single-link run (module docstring)."""
    src = _source(controller)
    asm = plant.assembly
    if len(asm.links) != 1 or asm.input_names != ("f_B", "m_B"):
        raise NotImplementedError("the audit handles one flexible link on a free base so far")
    h = data.dt
    full = _modes(asm.M, asm.K)
    Pf, w = full.Phi, full.omega
    nf, nm = w.size, plant.n_modes
    if not np.allclose(Pf[:, :nm], plant.Phi, atol=1e-9):
        raise RuntimeError("the plant's retained modes are not the leading modes of its mesh")
    T = asm.links[0].T
    Ti = np.linalg.inv(T) if T.shape[0] == T.shape[1] else np.linalg.pinv(T)
    MPhi = asm.M @ Pf  # z -> q: Pf^T M z
    # local link DOFs z_l = T z;  modal coordinates of the field: q_r = Pf^T M Ti z_l
    to_modal = (Ti.T @ MPhi).T  # (nf, n_local)
    n = data.t.size
    if n < 5:
        raise ValueError("the audit needs a run of at least 5 samples")
    Q = np.zeros((n, nf))
    QD = np.zeros((n, nf))
    Q[:, :nm] = data.x[:, :nm]
    QD[:, :nm] = data.x[:, nm:]
    QR = data.zr @ to_modal.T
    sl = slice(1, n - 1)
    qr = QR[sl]
    qdr = (QR[2:] - QR[:-2]) / (2.0 * h)
    qddr = (QR[2:] - 2.0 * QR[1:-1] + QR[:-2]) / h**2
    q, qd, u = Q[sl], QD[sl], data.u[sl]
    eq, edq = qr - q, qdr - qd
    nu_modal = 0.5 * (edq**2 + (w**2) * eq**2)
    nu = nu_modal.sum(axis=1)
    nu_tr = nu_modal[:, nm:].sum(axis=1)
    # Physical (local link DOF) quantities.
    to_local = T @ Pf  # q -> z_l
    zdr = qdr @ to_local.T
    # Generalized force of the field in local DOFs: R_l = Ti^T M Pf (qdd_r + w^2 q_r)  (Pf^-T = M Pf).
    R = (qddr + (w**2) * qr) @ (Ti.T @ MPhi).T
    z = q @ to_local.T
    dz = np.diff(z, axis=0)
    zeta_f = np.zeros(nf)
    zeta_f[:nm] = plant.zeta
    b = Pf.T @ asm.B  # (nf, 2) modal input matrix of the full mesh
    bu = u @ b.T
    md = _mean_disp(q[:-1], qd[:-1], q[1:], qd[1:], bu[:-1], w, zeta_f, h)
    md[:, nm:] = 0.0  # the plant does not move in the modes it drops
    mz = md @ to_local.T  # exact interval mean of z - z_k

    def smooth(a: Array, G: Array) -> Array:
        """int a . G over each interval, both linear in time (Simpson exact)."""
        a0, a1, g0, g1 = a[:-1], a[1:], G[:-1], G[1:]
        return h / 6.0 * np.sum(2 * a0 * g0 + a0 * g1 + a1 * g0 + 2 * a1 * g1, axis=1)

    def plant_side(G: Array, held: bool = False) -> Array:
        """int zd . G over each interval, exactly (G linear in time, or held at its left value)."""
        g0 = G[:-1]
        out = np.sum(g0 * dz, axis=1)
        if not held:
            out += np.sum((G[1:] - g0) * (dz - mz), axis=1)
        return out

    def work(G: Array, held: bool = False) -> Array:
        """int ed . G over each interval."""
        if held:
            a0 = zdr[:-1] + zdr[1:]
            return h / 2.0 * np.sum(a0 * G[:-1], axis=1) - plant_side(G, held=True)
        return smooth(zdr, G) - plant_side(G)

    nl = R.shape[1]
    base = [0, 1]
    tip = [nl - 2, nl - 1]

    def rows(A: Array, idx: list[int]) -> Array:
        G = np.zeros_like(R)
        G[:, idx] = A
        return G

    FrB_link = R[:, base]
    FrT_link = -R[:, tip]  # a tip wrench is applied *from* the link: generalized force -F_T
    R_int = R.copy()
    R_int[:, base] = 0.0
    R_int[:, tip] = 0.0
    W_B_link = work(rows(FrB_link, base)) - work(rows(u, base), held=True)
    W_T_link = work(rows(FrT_link, tip))  # actual tip wrench is 0 (free tip)
    W_int = work(R_int)
    # Plant damping acting on e: int ed^T D zd = int qd_r^T D_q qd - int qd^T D_q qd (the latter exactly
    # from the plant's energy: work of u minus the change of its energy).
    Dq = 2.0 * zeta_f * w
    E_p = 0.5 * np.sum(qd**2 + (w**2) * q**2, axis=1)
    plant_diss = np.sum(dz[:, base] * u[:-1], axis=1) - np.diff(E_p)
    DQ = qdr * Dq
    dq = np.diff(q, axis=0)
    cross = np.sum(DQ[:-1] * dq, axis=1) + np.sum((DQ[1:] - DQ[:-1]) * (dq - md), axis=1)
    W_damp = cross - plant_diss
    # Truncation: u does work on the dropped modes of the field's error, which the plant never feels.
    W_trunc = np.zeros(n - 3)
    if nf > nm:
        a = qdr[:, nm:]
        W_trunc = h / 2.0 * np.sum((a[:-1] + a[1:]) * bu[:-1, nm:], axis=1)
    # The actuator's view (controller log, held over the interval like the command it produced).
    L = data.log
    Vr_act = np.column_stack([L["yd_r0"], L["ydp_r0"]])[sl]
    Fr_act = np.column_stack([L["f_Br"], L["m_Br"]])[sl]
    if src.method == "marching":
        # (45) is a backward difference: the average velocity over [t_k-1, t_k]. Re-centred on t_k it is the
        # centred difference of the controller's own stored base values (no new information).
        Vr_full = np.column_stack([L["yd_r0"], L["ydp_r0"]])
        Vr_act = 0.5 * (Vr_full[1:-1] + Vr_full[2:])
    # Both sides interpolate their required values linearly inside an interval; the command is held.
    W_act = work(rows(Fr_act, base)) - work(rows(u, base), held=True) + _vr_correction(
        Vr_act, zdr[:, base], Fr_act, u, h)
    # The end effector's view: required tip velocities (47)-(48), required tip wrench (49)-(50).
    Vr_tip = np.column_stack([L["yd_rl"], L["ydp_rl"]])[sl]
    meas = np.column_stack([L["yl"], L["ypl"]])
    vd = np.vstack([np.zeros((1, 2)), np.diff(meas, axis=0) / h])[sl]
    Fr_tip = np.column_stack([L["f_Tr"], L["m_Tr"]])[sl]  # (49)-(50) as the controller applied them
    # The actuator's own discrete view: everything held over the interval as the controller computed it.
    # What separates it from W_act is the command's staircase against the smooth required wrench (ZOH).
    d = Fr_act[:-1] - u[:-1]
    W_act_held = h * np.sum(Vr_act[:-1] * d, axis=1) - np.sum(dz[:, base] * d, axis=1)
    W_tip = work(rows(Fr_tip, tip)) + _vr_correction(Vr_tip, zdr[:, tip], Fr_tip, np.zeros_like(Fr_tip), h)
    V = qd @ to_local.T
    ports = {
        "base.T": {"V": V[:, base], "Vr": Vr_act, "F": u, "Fr": Fr_act},
        "link.B": {"V": V[:, base], "Vr": zdr[:, base], "F": u, "Fr": FrB_link},
        "link.T": {"V": V[:, tip], "Vr": zdr[:, tip], "F": np.zeros_like(FrT_link), "Fr": FrT_link},
        "tip.B": {"V": V[:, tip], "Vr": Vr_tip, "F": np.zeros_like(Fr_tip), "Fr": Fr_tip},
    }
    W = {"base.T": W_act, "base.T.held": W_act_held, "link.B": W_B_link, "link.T": W_T_link, "tip.B": W_tip,
         "link.interior": W_int, "link.damping": W_damp, "link.truncation": W_trunc,
         "plant.dissipation": plant_diss, "plant.actuator_work": np.sum(dz[:, base] * u[:-1], axis=1)}
    info = {"n_modes_plant": nm, "n_modes_mesh": nf, "propagation": src.method, "end_effector": src.tip,
            "tip_velocity_error": Vr_tip - vd, "tip_integrals": np.column_stack([L["int_ef"], L["int_em"]])[sl],
            "max_interior_force": float(np.abs(R_int).max()), "max_base_force_field": float(np.abs(FrB_link).max())}
    return Flows(t=data.t[sl], dt=h, nu=nu, nu_truncated=nu_tr, W=W, ports=ports, info=info)
