"""Certification over a declared family of plants, and the damping metric of issue 17.

A robot's ``plant_set:`` (:class:`vdcgraph.description.damping.PlantSet`) lists plants that differ from the
controller's model in ``EI_scale``, ``rho_scale``, ``zeta`` and a payload at the end effector (``payload``,
``payload_inertia``). The controller does not depend on the plant section, so it is built once and every member's sampled closed loop is certified exactly by
:func:`vdcgraph.analysis.stability.stability` (the same one-step map ``simulate`` runs).

The damping metric, per flexible plant mode i of a member: the smallest damping ratio
``-Re(s) / |s|`` (``s = ln(lambda) / dT``) over *every* closed-loop eigenvalue whose frequency lies within
``band`` (relative) of that member's open-loop mode frequency f_i. A filter pole near the mode makes "which
eigenvalue is mode i" ambiguous; the metric does not choose. Over the set, the worst member counts.

The time-domain check: after a one-sample impulse of the base force, the time for the tip's flexible
deflection (the flexible modes' part of y(l)) to fall to a tenth of its peak and stay there.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

__all__ = ["MemberResult", "PlantSetReport", "certify_plant_set", "closed_loop", "eigen", "impulse_decay",
           "member_model", "mode_damping", "nominal_member", "vibration_growth"]

Array = NDArray[np.float64]

VIBRATION_HZ = 1.0
"""Eigenvalues at or above this frequency [Hz] are "vibration" for the growth-rate requirement; below it
live the tracking law's slow integral and jet-filter modes (-1.4e-3 /s on System I), which the damping
paths do not touch."""


def member_model(model: Any, member: dict[str, float]) -> Any:
    """``model`` with its plant section set to a member's values (``EI_scale``, ``rho_scale``, ``zeta``,
    ``payload``, ``payload_inertia``, already checked by the plant set's spec)."""
    return dataclasses.replace(model, plant=dataclasses.replace(model.plant, **member))


def closed_loop(plant: Any, ctrl: Any) -> Array:
    """The one-sample map of ``[x_plant, s_controller]`` at zero reference, from the matrices.

    Equal to :func:`vdcgraph.analysis.stability.closed_loop_matrix` (which steps the functions; a test
    checks it) but one product per block: what the tuner evaluates many times.
    """
    Ad, Bd = plant.discrete_matrices()
    n_p, ns, nm = plant.n_state, ctrl.n_state, ctrl.n_meas
    Cx = np.zeros((nm, n_p))
    Cx[:, : plant.n_modes] = plant.C
    M = ctrl.M
    Ms_s, Ms_y = M[:ns, :ns], M[:ns, ns : ns + nm]
    Mu_s, Mu_y = M[ns : ns + ctrl.n_u, :ns], M[ns : ns + ctrl.n_u, ns : ns + nm]
    return np.block([[Ad + Bd @ Mu_y @ Cx, Bd @ Mu_s], [Ms_y @ Cx, Ms_s]])


def _s_plane(lam: NDArray[np.complex128], dt: float) -> NDArray[np.complex128]:
    with np.errstate(divide="ignore"):
        return np.where(lam != 0, np.log(lam.astype(complex)), complex(-745.0, 0.0)) / dt


def eigen(A: Array) -> tuple[NDArray[np.complex128], Array]:
    """Eigenvalues of ``A`` and their participation factors ``|l_i r_i|`` (rows: states, normalized)."""
    lam, vl, vr = scipy.linalg.eig(A, left=True, right=True)
    part = np.abs(vl.conj() * vr)
    return lam, part / np.maximum(part.sum(axis=0, keepdims=True), 1e-300)


def mode_damping(lam: NDArray[np.complex128], dt: float, mode_hz: Array, band: float,
                 part: Array | None = None, plant_hz: Array | None = None) -> Array:
    """The damping metric: per mode frequency f_i [Hz], the smallest damping ratio of the eigenvalues
    ``lam`` (discrete, period ``dt`` [s]) with frequency in ``[(1 - band) f_i, (1 + band) f_i]``
    (1.0 when none is there).

    With the participation factors ``part`` (states ``[q, qd]`` of the plant's modes first) and the plant's
    open-loop frequencies ``plant_hz`` [Hz], an eigenvalue that is mostly (> 50 %) a plant mode whose own
    frequency is outside the band is not counted: a mode above Nyquist aliased into the band (a 1 kHz mode
    of a 1 ms loop appears near 0-500 Hz with the apparent damping ratio of its true decay rate over the
    aliased frequency), not the mode the band is about. Controller (filter) poles are always counted.
    """
    s = _s_plane(lam, dt)
    f = np.abs(s.imag) / (2 * math.pi)
    zeta = -s.real / np.maximum(np.abs(s), 1e-300)
    owner = share = None
    if part is not None and plant_hz is not None:
        n = len(plant_hz)
        per_mode = part[:n] + part[n : 2 * n]
        owner, share = np.argmax(per_mode, axis=0), per_mode.max(axis=0)
    out = np.ones(len(mode_hz))
    for i, fi in enumerate(mode_hz):
        sel = np.abs(f - fi) <= band * fi
        if owner is not None:
            alien = (share > 0.5) & (np.abs(plant_hz[owner] - fi) > band * fi)
            sel &= ~alien
        if sel.any():
            out[i] = float(zeta[sel].min())
    return out


def vibration_growth(lam: NDArray[np.complex128], dt: float) -> float:
    """The largest growth rate ln|lambda| / dT [1/s] among eigenvalues at or above :data:`VIBRATION_HZ`."""
    s = _s_plane(lam, dt)
    sel = np.abs(s.imag) / (2 * math.pi) >= VIBRATION_HZ
    return float(s.real[sel].max()) if sel.any() else -math.inf


def flexible_hz(plant: Any, modes: int) -> Array:
    """The first ``modes`` flexible open-loop frequencies of a plant [Hz]."""
    return plant.omega[plant.n_rigid : plant.n_rigid + modes] / (2 * math.pi)


@dataclass(frozen=True)
class MemberResult:
    """One member of a plant set: its parameters, certificate and damping metric."""

    index: int
    params: dict[str, float]
    verdict: str
    spectral_radius: float
    least_stable: dict[str, Any]
    vibration_growth: float
    mode_hz: tuple[float, ...]
    mode_zeta: tuple[float, ...]


@dataclass(frozen=True)
class PlantSetReport:
    """What :func:`certify_plant_set` found (``verdict``: stable only if every member is)."""

    robot: str
    verdict: str
    members: tuple[MemberResult, ...]
    worst: int  # the member with the largest spectral radius
    worst_damping: tuple[int, ...]  # per mode, the member with the smallest metric
    band: float
    elapsed: float
    settings: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def mode_minimum(self, i: int = 0) -> float:
        """The worst member's damping metric of flexible mode i (0: mode 1)."""
        return self.members[self.worst_damping[i]].mode_zeta[i]

    def text(self) -> str:
        w = self.members[self.worst]
        e = w.least_stable
        stable = sum(m.verdict == "stable" for m in self.members)
        lines = [f"{self.robot}: plant set of {len(self.members)} members -> {self.verdict.upper()} "
                 f"({stable} of {len(self.members)} certified stable, {self.elapsed:.1f} s)",
                 f"  worst member #{w.index} {_params(w.params)}: spectral radius {w.spectral_radius:.7f}",
                 f"    least-stable eigenvalue {e['frequency_hz']:.4g} Hz, growth {e['growth_rate']:.4g} /s, "
                 f"zeta {e['damping_ratio']:.3g}, {e['where']}",
                 f"  largest vibration growth rate (>= {VIBRATION_HZ:g} Hz) over the set: "
                 f"{max(m.vibration_growth for m in self.members):.4g} /s"]
        for i, k in enumerate(self.worst_damping):
            m = self.members[k]
            lines.append(f"  mode {i + 1}: worst damping {m.mode_zeta[i]:.4g} (member #{m.index} {_params(m.params)}, "
                         f"{m.mode_hz[i]:.4g} Hz, band +-{100 * self.band:g} %)")
        extra = [k for k in ("payload", "payload_inertia") if any(m.params.get(k, 0.0) for m in self.members)]
        heads = {"payload": "payload", "payload_inertia": "J_pay"}
        lines.append(f"    {'#':>3s} {'EI_scale':>8s} {'rho_sc':>7s} {'zeta':>8s} "
                     + "".join(f"{heads[k]:>8s} " for k in extra) + f"{'radius':>10s} {'vib. growth':>11s}  "
                     + " ".join(f"{'zeta_' + str(i + 1):>8s}" for i in range(len(self.worst_damping))))
        for m in self.members:
            lines.append(f"    {m.index:3d} {m.params['EI_scale']:8.4g} {m.params['rho_scale']:7.4g} "
                         f"{m.params['zeta']:8.3g} " + "".join(f"{m.params.get(k, 0.0):8.4g} " for k in extra)
                         + f"{m.spectral_radius:10.7f} {m.vibration_growth:11.4g}  "
                         + " ".join(f"{z:8.4f}" for z in m.mode_zeta))
        return "\n".join(lines)


def _params(p: dict[str, float]) -> str:
    """A member's parameters (a zero payload left out)."""
    return ", ".join(f"{k} {v:.4g}" for k, v in p.items() if v or not k.startswith("payload"))


def nominal_member(model: Any) -> dict[str, float]:
    """The file's own plant as a member (every plant-set parameter at its ``plant`` value)."""
    from vdcgraph.description.damping import PLANT_SET_PARAMETERS

    return {k: float(getattr(model.plant, k)) for k in PLANT_SET_PARAMETERS}


def certify_plant_set(model: Any, members: list[dict[str, float]] | None = None, *,
                      controller: Any = None, modes: int | None = None, band: float | None = None
                      ) -> PlantSetReport:
    """Certify every member of the robot's plant set (or of ``members``) and measure its damping.

    Parameters
    ----------
    model : vdcgraph.graph.Model
    members : list of dict, optional
        ``{EI_scale, rho_scale, zeta, payload, payload_inertia}`` each; default ``model.plant_set.members(model.plant)`` (the nominal
        plant alone when the file declares no set).
    controller : optional
        A prebuilt controller (default: built once from ``model``).
    modes, band : optional
        Flexible modes the metric follows and its relative band; default the plant set's.

    Returns
    -------
    PlantSetReport
    """
    from vdcgraph import control
    from vdcgraph import plant as plant_mod
    from vdcgraph.analysis.stability import stability

    t0 = time.perf_counter()
    ps = model.plant_set
    members = ps.members(model.plant) if members is None else members
    if not members:
        members = [nominal_member(model)]
    modes = int(ps.modes if modes is None else modes)
    band = float(ps.band if band is None else band)
    C = controller if controller is not None else control.build(model)
    out = []
    for i, mem in enumerate(members):
        mm = member_model(model, mem)
        P = plant_mod.build_plant(mm)
        rep = stability(mm, top=1, plant=P, controller=C)
        lam, part = eigen(closed_loop(P, C))
        hz = flexible_hz(P, modes)
        e = rep.least_stable[0] if rep.least_stable else None
        out.append(MemberResult(
            index=i, params=dict(mem), verdict=rep.verdict, spectral_radius=rep.spectral_radius,
            least_stable=dataclasses.asdict(e) if e else {}, vibration_growth=vibration_growth(lam, P.dt),
            mode_hz=tuple(map(float, hz)), mode_zeta=tuple(map(float, mode_damping(lam, P.dt, hz, band, part, P.omega / (2 * math.pi))))))
    worst = max(range(len(out)), key=lambda k: out[k].spectral_radius)
    worst_d = tuple(min(range(len(out)), key=lambda k: out[k].mode_zeta[i]) for i in range(modes))
    verdict = "stable" if all(m.verdict == "stable" for m in out) else (
        "unstable" if any(m.verdict == "unstable" for m in out) else "marginal")
    return PlantSetReport(robot=model.name, verdict=verdict, members=tuple(out), worst=worst,
                          worst_damping=worst_d, band=band, elapsed=time.perf_counter() - t0,
                          settings={"modes": modes})


def impulse_decay(plant: Any, ctrl: Any, *, duration: float = 10.0, impulse: float = 1.0,
                  input_name: str = "f_B") -> tuple[Array, Array, float]:
    """The tip's flexible deflection after a one-sample impulse of a base input, and its 10x decay time.

    The input ``impulse`` [N] (or [N m]) is held over the first period; the loop then runs at zero
    reference (the exact sampled closed loop, :func:`closed_loop`).

    Returns
    -------
    t : ndarray
        Sample times [s].
    y : ndarray
        Flexible part of the tip deflection y(l) [m] (the flexible modes' share of the measurement).
    t10 : float
        First time after which |y| stays below a tenth of its peak [s]; ``inf`` if not within ``duration``.
    """
    A = closed_loop(plant, ctrl)
    _, Bd = plant.discrete_matrices()
    n = round(duration / plant.dt)
    w = np.zeros(A.shape[0])
    w[: plant.n_state] = Bd[:, list(plant.input_names).index(input_name)] * impulse
    tip = [i for i, s in enumerate(plant.sensor_names) if s == "yl" or s.endswith(".yl")][-1]
    row = np.zeros(A.shape[0])
    row[plant.n_rigid : plant.n_modes] = plant.C[tip, plant.n_rigid :]
    y = np.empty(n)
    for k in range(n):
        y[k] = row @ w
        w = A @ w
    t = np.arange(n) * plant.dt
    env = np.maximum.accumulate(np.abs(y)[::-1])[::-1]
    below = np.flatnonzero(env <= env[0] / 10.0)
    return t, y, float(t[below[0]]) if below.size else math.inf


def plant_set_command(model: Any, *, as_json: bool = False) -> int:
    """``vdcgraph stability FILE --plant-set``: print the report; exit 0 if every member is stable, else 1."""
    import json

    from vdcgraph.errors import ConfigError

    if model.controller.type == "open_loop":
        raise ConfigError(f"{model.source_path}: stability needs a feedback controller (controller.type is open_loop)")
    rep = certify_plant_set(model)
    print(json.dumps(rep.to_dict(), indent=2) if as_json else rep.text())
    return 0 if rep.verdict == "stable" else 1
