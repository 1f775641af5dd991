"""Certified stability: the exact one-step map of the sampled closed loop and its spectrum.

The plant (linear, integrated exactly over a zero-order hold) and the controller (linear in its
measurements, its state and the reference) form a linear time-invariant sampled system. With the
reference at zero, one sample maps the joint state ``w = [x_plant, s_controller]`` linearly to the next
one: ``w+ = A w``. We form A column by column, by stepping the very same ``measure``, ``step`` functions
the simulation uses with unit vectors, so the certificate cannot drift from what ``simulate`` runs.

Each eigenvalue is located by its participation factors ``p_i = |l_i r_i|`` (left and right eigenvectors;
independent of how the states are scaled): the plant mode or controller block it lives in. Eigenvalues
exactly at 1 whose eigenvector neither moves the plant nor changes a command are *structural*: an
offset of stored controller memory that nothing observes; they are named, not called unstable.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from vdcgraph.description.limits import MAX_CLOSED_LOOP_STATES
from vdcgraph.errors import ConfigError

if TYPE_CHECKING:
    from vdcgraph.graph.model import Model

__all__ = ["Eigenvalue", "StabilityReport", "closed_loop_matrix", "stability"]

# |lambda| within this of 1 is "marginal" rather than stable or unstable.
_MARGIN = 1e-9
# Below this many states the eigenproblem runs on one BLAS thread: OpenBLAS's threads do not pay on such sizes
# and on a busy machine cost dearly (2 shared cores, load ~8: system1_robust 0.32 s with 2 threads, 0.024 s
# with 1; chain10, 1004 states, 41 s against 2.0 s).
_ONE_THREAD_BELOW = 2000


def blas_threads(n: int) -> Any:
    """Context limiting BLAS to one thread for problems of fewer than ``_ONE_THREAD_BELOW`` states (numpy's and
    scipy's OpenBLAS alike, also once they are loaded: what setting ``OMP_NUM_THREADS`` cannot do)."""
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1 if n < _ONE_THREAD_BELOW else None, user_api="blas")  # None: as they are


@dataclass(frozen=True)
class Eigenvalue:
    """One closed-loop eigenvalue, in the units a user thinks in.

    Attributes
    ----------
    magnitude : float
        |lambda| per sample [-].
    frequency_hz : float
        |arg lambda| / (2 pi dT) [Hz] (0 to the Nyquist frequency).
    growth_rate : float
        ln|lambda| / dT [1/s]: positive grows, negative decays.
    damping_ratio : float
        -ln|lambda| / |ln lambda| [-] (1 for a real positive eigenvalue that decays).
    where : str
        The plant mode or controller block with the largest participation.
    participation : float
        That participation share [0, 1].
    structural : bool
        An exact unit eigenvalue that nothing observes (see the module docstring).
    """

    real: float
    imag: float
    magnitude: float
    frequency_hz: float
    growth_rate: float
    damping_ratio: float
    where: str
    participation: float
    structural: bool = False
    note: str = ""


@dataclass(frozen=True)
class StabilityReport:
    """What :func:`stability` found."""

    robot: str
    dt: float
    n_state: int
    spectral_radius: float
    verdict: str
    least_stable: tuple[Eigenvalue, ...]
    structural: tuple[Eigenvalue, ...]
    flexible_modes: tuple[dict[str, Any], ...]
    elapsed: float
    settings: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def text(self) -> str:
        """A readable report."""
        lines = [
            f"{self.robot}: spectral radius {self.spectral_radius:.6f} per sample (dT = {self.dt * 1e3:g} ms) "
            f"-> {self.verdict.upper()}",
            f"  closed-loop state: {self.n_state}   ({self.elapsed:.2f} s)",
            "  least-stable eigenvalues:",
            f"    {'|lambda|':>10s} {'f [Hz]':>9s} {'growth [1/s]':>13s} {'zeta':>9s}  where",
        ]
        for e in self.least_stable:
            lines.append(f"    {e.magnitude:10.6f} {e.frequency_hz:9.3f} {e.growth_rate:13.4g} {e.damping_ratio:9.2e}"
                         f"  {e.where} ({100 * e.participation:.0f} %){'  ' + e.note if e.note else ''}")
        if self.structural:
            lines.append(f"  structural unit eigenvalues ({len(self.structural)}): {self.structural[0].note}")
        if self.flexible_modes:
            lines.append("  flexible plant modes in the closed loop:")
            for m in self.flexible_modes:
                lines.append(f"    mode {m['mode']}: open loop {m['open_loop_hz']:.4g} Hz (zeta {m['plant_zeta']:.3g})"
                             f" -> closed loop {m['closed_loop_hz']:.4g} Hz, zeta {m['closed_loop_zeta']:.3g}")
        return "\n".join(lines)


def closed_loop_matrix(plant: Any, controller: Any) -> tuple[NDArray[np.float64], list[str]]:
    """The exact one-sample map ``A`` of ``[x_plant, s_controller]`` at zero reference, and state labels."""
    n_p, n_c = plant.n_state, controller.n_state
    n = n_p + n_c
    A = np.empty((n, n))
    ref = np.zeros(controller.n_ref)
    u = np.zeros(len(plant.input_names))
    for i in range(n):
        x = np.zeros(n_p)
        s = np.zeros(n_c)
        if i < n_p:
            x[i] = 1.0
        else:
            s[i - n_p] = 1.0
        controller.step(s, plant.measure(x), ref, u)
        plant.step(x, u)
        A[:n_p, i] = x
        A[n_p:, i] = s
    return A, _labels(plant, controller)


def _labels(plant: Any, controller: Any) -> list[str]:
    out = []
    for _part in ("q", "qd"):  # a mode's q and qd share one label: participation is summed per mode
        for i, w in enumerate(plant.omega):
            kind = "rigid" if i < plant.n_rigid else f"{w / (2 * math.pi):.4g} Hz"
            out.append(f"plant mode {i} ({kind})")
    labels = controller.state_labels() if hasattr(controller, "state_labels") else []
    return out + [f"controller: {lab}" for lab in labels]


def _group(label: str) -> str:
    """Participation is summed per plant mode (q and qd together) and per controller block."""
    if label.startswith("controller: "):
        return label.split(" node ")[0].split(" filter ")[0] + (" filter" if " filter " in label else "")
    return label


# A structural eigenvalue is 1 to round-off: within 3e-11 of 1 on every bundled robot (with the damping paths'
# filters balanced, vdcgraph.control.damping.discretize; their canonical form had put system1_damped's at
# 1.7e-10 and, without its tip integrals, system2_damped's at 2e-8). Genuine slow modes sit much farther: the
# slowest, System II's tip integral (49) (k_fI = 0.108 N/m), is 4.8e-7 from 1 (-4.8e-4 /s); the next ones
# 4.5e-5 and more. 1e-8 (a decay of 1e-5 /s at 1 kHz) lies between. (It was 1e-6, which took System II's
# integral mode for structural when the null-space count below was one too high: system2_damped reported
# 0.9995009 instead of 0.9999995.)
_STRUCTURAL_TOL = 1e-8

_STRUCTURAL_NOTE = ("rigid offsets (a shift, a tilt) of the controller's stored required positions (tip "
                    "integrators, the stored field or the jet filters' copies): the required velocities and "
                    "wrenches, differences of that memory, do not see them, and neither does the plant")


def _structural(A: NDArray[np.float64], lam: NDArray[np.complex128], n_plant: int) -> set[int]:
    """Indices of the eigenvalues at 1 that belong to controller memory the plant never sees.

    Such a direction is a controller state ``s`` with ``A [0; s] = [0; s]``: it changes no command (the
    plant rows stay 0) and persists. We find how many independent ones exist from the null space of
    ``A[:, ctrl] - [0; I]`` (columns normalized, since the states' scales differ by decades) and set aside
    that many of the eigenvalues closest to 1. Testing computed eigenvectors instead is unreliable: a
    repeated unit eigenvalue next to slow modes has ill-determined eigenvectors.

    The count is only an upper bound: the states' scales differ by decades, so a direction that does move the
    plant, but through a small gain (a tip integral (49)-(50)) or through badly scaled filter rows, can fall
    under the rank tolerance. Only eigenvalues within :data:`_STRUCTURAL_TOL` of 1 (round-off) are therefore
    candidates: a slow mode that the plant sees is never set aside however small its coupling.
    """
    cluster = [int(i) for i in np.argsort(np.abs(lam - 1.0)) if abs(lam[i] - 1.0) < _STRUCTURAL_TOL]
    if not cluster:
        return set()
    n = A.shape[0]
    M = A[:, n_plant:].copy()
    M[n_plant:, :] -= np.eye(n - n_plant)
    norms = np.linalg.norm(M, axis=0)
    norms[norms == 0.0] = 1.0
    import scipy.linalg  # here, not at import: simulate imports this module (blas_threads)

    sv = scipy.linalg.svdvals(M / norms)
    k = int(np.sum(sv < 1e-10 * sv[0])) + (M.shape[1] - sv.size if M.shape[1] > sv.size else 0)
    return set(cluster[: min(k, len(cluster))])


def stability(model: Model, *, top: int = 8, n_flexible: int = 3, plant: Any = None,
              controller: Any = None) -> StabilityReport:
    """Certify (or refute) the closed-loop stability of a robot, exactly.

    Parameters
    ----------
    model : vdcgraph.graph.Model
        The compiled robot (its plant and controller sections are used as they are).
    top : int
        How many least-stable eigenvalues to report.
    n_flexible : int
        How many of the lowest flexible plant modes to follow into the closed loop.
    plant, controller : optional
        Prebuilt ones (e.g. a plant with other settings) instead of building them from ``model``.

    Returns
    -------
    StabilityReport
        ``verdict`` is ``"stable"`` (spectral radius below 1 - 1e-9 once structural eigenvalues are set
        aside), ``"marginal"`` or ``"unstable"``.

    Examples
    --------
    >>> import vdcgraph
    >>> report = vdcgraph.stability(vdcgraph.load_robot("system1_robust"))
    >>> report.verdict, round(report.spectral_radius, 7)
    ('stable', 0.9999986)
    >>> report.n_state, round(report.least_stable[0].growth_rate, 5)   # states; the slowest decay [1/s]
    (124, -0.00141)
    """
    from vdcgraph import control
    from vdcgraph import plant as plant_mod

    if getattr(model.plant, "model", "small_motion") == "large_motion":
        from vdcgraph.errors import Location

        raise ConfigError("the exact stability certificate is for the linear (small-motion) plant: the "
                          "large-motion plant is nonlinear, its loop has no one-sample matrix "
                          "(got plant.model 'large_motion'); certify the small-motion model of the robot "
                          "(plant: {model: small_motion}: its frozen linearization at rest), and see "
                          "vdcgraph.analysis.frozen_time for the frozen-time curve along the run",
                          Location(str(model.source_path)), "plant.model")
    t0 = time.perf_counter()
    with blas_threads(0):  # the plant's eigenproblem and its many 3x3 exponentials: small BLAS work
        P = plant if plant is not None else plant_mod.build_plant(model)
        C = controller if controller is not None else control.build(model)
    n = P.n_state + C.n_state
    if n > MAX_CLOSED_LOOP_STATES:
        raise ConfigError(f"{model.source_path or model.name}: the closed loop has {n} states ({P.n_state} plant, "
                          f"{C.n_state} controller); stability solves a dense eigenproblem of that size, at most "
                          f"{MAX_CLOSED_LOOP_STATES} (fewer sections, elements or plant.flexible_modes)")
    with blas_threads(n):
        return _certify(model, P, C, t0, top, n_flexible)


def _certify(model: Any, P: Any, C: Any, t0: float, top: int, n_flexible: int) -> StabilityReport:
    dt = P.dt
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        A, labels = closed_loop_matrix(P, C)
    if not np.isfinite(A).all():
        raise ConfigError(f"{model.source_path or model.name}: one sample of the closed loop from a unit state "
                          "overflows doubles: parameters this extreme diverge at once and cannot be analysed "
                          "(simulate shows the divergence)")
    import scipy.linalg

    lam, vl, vr = scipy.linalg.eig(A, left=True, right=True)
    part = np.abs(vl.conj() * vr)
    part /= np.maximum(part.sum(axis=0, keepdims=True), 1e-300)
    groups = [_group(lab) for lab in labels]
    names = sorted(set(groups), key=groups.index)
    gidx = np.array([names.index(g) for g in groups])
    G = np.zeros((len(names), lam.size))
    np.add.at(G, gidx, part)

    structural_idx = _structural(A, lam, P.n_state)
    eig: list[Eigenvalue] = []
    for i, z in enumerate(lam):
        j = int(np.argmax(G[:, i]))
        log = np.log(z) if z != 0 else complex(-745.0, 0.0)
        structural = i in structural_idx
        eig.append(Eigenvalue(
            real=float(z.real), imag=float(z.imag), magnitude=float(abs(z)),
            frequency_hz=float(abs(log.imag) / (2 * math.pi * dt)), growth_rate=float(log.real / dt),
            damping_ratio=float(-log.real / abs(log)) if abs(log) > 0 else 0.0,
            where=_where(names[j], P, dt), participation=float(G[j, i]), structural=structural,
            note=_STRUCTURAL_NOTE if structural else ""))
    live = [e for e in eig if not e.structural]
    live.sort(key=lambda e: -e.magnitude)
    radius = live[0].magnitude if live else 0.0
    verdict = "unstable" if radius > 1 + _MARGIN else ("stable" if radius < 1 - _MARGIN else "marginal")
    flex = _flexible_modes(P, lam, G, names, n_flexible, dt)
    return StabilityReport(
        robot=model.name, dt=dt, n_state=int(A.shape[0]), spectral_radius=radius, verdict=verdict,
        least_stable=tuple(_dedupe(live)[:top]), structural=tuple(e for e in eig if e.structural),
        flexible_modes=tuple(flex), elapsed=time.perf_counter() - t0,
        settings={"plant_modes": P.n_modes, "plant_zeta": float(P.zeta.max()) if P.zeta.size else 0.0})


def _dedupe(eigs: list[Eigenvalue]) -> list[Eigenvalue]:
    """Keep one of each complex-conjugate pair."""
    out = []
    for e in eigs:
        if e.imag < -1e-12 and any(abs(o.real - e.real) < 1e-12 and abs(o.imag + e.imag) < 1e-12 for o in out):
            continue
        out.append(e)
    return out


def _where(group: str, P: Any, dt: float) -> str:
    """Readable location; for a plant mode above Nyquist, the frequency it aliases to."""
    if not group.startswith("plant mode"):
        return group
    i = int(group.split()[2])
    f = float(P.omega[i] / (2 * math.pi))
    nyquist = 0.5 / dt
    if f > nyquist:
        alias = abs(f - round(f * dt) / dt)
        return f"{group}, aliased to {alias:.4g} Hz"
    return group


def _flexible_modes(P: Any, lam: NDArray[np.complex128], G: NDArray[np.float64], names: list[str],
                    count: int, dt: float) -> list[dict[str, Any]]:
    out = []
    for i in range(P.n_rigid, min(P.n_modes, P.n_rigid + count)):
        name = next((n for n in names if n.startswith(f"plant mode {i} ")), None)
        if name is None:
            continue
        j = int(np.argmax(G[names.index(name)]))
        # as for the least-stable list: a deadbeat eigenvalue (0) as the smallest double's logarithm
        log = np.log(lam[j]) if lam[j] != 0 else complex(-745.0, 0.0)
        out.append({
            "mode": i, "open_loop_hz": float(P.omega[i] / (2 * math.pi)), "plant_zeta": float(P.zeta[i]),
            "closed_loop_hz": float(abs(log.imag) / (2 * math.pi * dt)),
            "closed_loop_zeta": float(-log.real / abs(log)) if abs(log) > 0 else 0.0,
            "growth_rate": float(log.real / dt),
        })
    return out
