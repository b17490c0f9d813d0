"""Which closed-loop modes move the TCP: eigenvector participation of the task coordinates.

A mode of the linearized loop z' = A z is an eigenpair (s, w). Its velocity part
v = w[velocity rows] (the plant's velocities) carries the kinetic energy
1/2 v^H Mbar v with the whole-body inertia of eq. (20) in the plant's coordinates:
Mbar is M(q) with its base block replaced by M_adm and the blocks that couple base
and upper body by 0. The TCP carries 1/2 xd^H Lambda xd of it, xd = J v the task's
velocity and Lambda = (J Mbar^-1 J^T)^-1 the task-space inertia. Their ratio, the
mode's *TCP share*, lies in [0, 1] (J^T Lambda J is Mbar projected onto the task's
directions): 1 for a mode in which only the task coordinates move, 0 for a
null-space mode that leaves the TCP still. A *TCP mode* has a share above TCP_SHARE.

The second identification scales the TCP stiffness K by STIFFNESS_STEP and matches
each pole to the nearest of the scaled loop: the exponent d ln|s| / d ln K is 1/2
for a mode the TCP spring sets (|s| = sqrt(k / m)) and 0 for one it does not touch
(the null-space modes). It tells only for oscillations: a pair damped above
OSCILLATION_ZETA is nearly two real poles, of which one (-d/m) the damping sets
alone. Without compensation the two can part: a mode that the TCP
spring sets may carry most of its kinetic energy in the base and the null space.

The damping ratio of a pole s is zeta = -Re(s) / |s|; the double diagonalization
designs the TCP's modes for zeta = xi (impedance.damping_ratio), which the TCP
modes' zeta is held against.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from wbimp_drake.analysis.admittance_sweep import AdmittanceSweep

# A TCP mode carries more than this share of its kinetic energy at the TCP ...
TCP_SHARE = 0.5
# ... and its |s| grows with the TCP stiffness K at least as K^STIFFNESS_EXPONENT.
STIFFNESS_EXPONENT = 0.25
# The factor on K of the scaled linearization (small: the poles must stay matched).
STIFFNESS_STEP = 1.1
# A pair damped above this is nearly two real poles, one set by the damping alone:
# not an oscillation of the TCP's spring.
OSCILLATION_ZETA = 0.95


@dataclasses.dataclass(frozen=True)
class Mode:
    """One pole of the loop and how much of its motion is the TCP's."""

    pole: complex
    tcp_share: float  # of the mode's kinetic energy (see the module docstring)
    # d ln|s| / d ln K of the TCP stiffness K: 1/2 for a mode the TCP spring sets
    # alone, 0 for one it does not touch; nan where not measured.
    stiffness_exponent: float = float("nan")

    @property
    def zeta(self) -> float:
        """The damping ratio -Re(s) / |s| (1 for a real pole at s < 0)."""
        return float(-self.pole.real / abs(self.pole)) if self.pole != 0 else float("nan")

    @property
    def omega(self) -> float:
        """|s| (rad/s): the undamped natural frequency of the pair."""
        return float(abs(self.pole))

    @property
    def moves_tcp(self) -> bool:
        """Whether the TCP carries more than TCP_SHARE of the mode's kinetic energy."""
        return self.tcp_share > TCP_SHARE

    @property
    def set_by_stiffness(self) -> bool:
        """Whether |s| grows with the TCP stiffness faster than K^STIFFNESS_EXPONENT."""
        return self.stiffness_exponent > STIFFNESS_EXPONENT


def whole_body_inertia(M: np.ndarray, m_adm: Sequence[float] | np.ndarray) -> np.ndarray:
    """Mbar of eq. (20) in the plant's coordinates: M with the base block diag(m_adm)
    and no coupling between base and upper body."""
    nr = len(m_adm)
    Mbar = np.array(M, dtype=float)
    Mbar[:nr, :] = 0.0
    Mbar[:, :nr] = 0.0
    Mbar[:nr, :nr] = np.diag(m_adm)
    return Mbar


def tcp_share(v: np.ndarray, J: np.ndarray, Mbar: np.ndarray) -> float:
    """The share of the kinetic energy of velocity ``v`` (complex) that the task
    coordinates xd = J v carry (see the module docstring)."""
    total = float(np.real(np.conj(v) @ Mbar @ v))
    if total <= 0.0:
        return 0.0
    Lambda = np.linalg.inv(J @ np.linalg.solve(Mbar, J.T))
    xd = J @ v
    return float(np.real(np.conj(xd) @ Lambda @ xd)) / total


def modes_of(A: np.ndarray, velocity_rows: np.ndarray | Sequence[int], J: np.ndarray,
             Mbar: np.ndarray) -> list[Mode]:
    """[Mode] of every eigenvalue of A, one per conjugate pair (Im s >= 0), slowest
    decay first. ``velocity_rows``: where the plant's velocities sit in A's state;
    ``J``: the task Jacobian over them; ``Mbar``: whole_body_inertia."""
    values, vectors = np.linalg.eig(A)
    return _paired(values, vectors[velocity_rows], J, Mbar)


def sweep_modes(sweep: AdmittanceSweep, m_adm: float, d_adm: float,
                compensation: bool) -> list[Mode]:
    """[Mode] of the poles that decide stability (analysis/stability.py's remaining
    poles) of an AdmittanceSweep's loop at (m_adm, d_adm) of its first base axis."""
    A = sweep.linearize_at(m_adm, d_adm, compensation)
    values, vectors = np.linalg.eig(sweep.pole_filter.reduce(A))
    lifted = sweep.pole_filter.keep @ vectors  # back into the Diagram's state
    loop, context = sweep.loop, sweep.context
    plant_context = loop.plant.GetMyContextFromRoot(context)
    Mbar = whole_body_inertia(loop.plant.CalcMassMatrix(plant_context), m_adm * sweep.mass_ratio)
    J = loop.controller.plant_task_jacobian(loop.controller.GetMyContextFromRoot(context))
    return _paired(values, lifted[loop.state_layout(context).v], J, Mbar)


def with_stiffness_exponents(sweep: AdmittanceSweep, m_adm: float, d_adm: float,
                             compensation: bool, modes: list[Mode] | None = None,
                             step: float = STIFFNESS_STEP) -> list[Mode]:
    """sweep_modes' [Mode] with stiffness_exponent: each pole matched to the nearest
    pole of the loop with the TCP stiffness scaled by ``step``."""
    modes = sweep_modes(sweep, m_adm, d_adm, compensation) if modes is None else modes
    controller = sweep.loop.controller
    context = controller.GetMyMutableContextFromRoot(sweep.context)
    stiffness = np.asarray(sweep.scenario.impedance.stiffness, dtype=float)
    controller.set_stiffness(context, step * stiffness)
    try:
        scaled = np.array([mode.pole for mode in sweep_modes(sweep, m_adm, d_adm, compensation)])
    finally:
        controller.set_stiffness(context, stiffness)
    return [dataclasses.replace(mode, stiffness_exponent=float(
        np.log(abs(scaled[np.argmin(np.abs(scaled - mode.pole))]) / abs(mode.pole)) / np.log(step)))
        for mode in modes]


def _paired(values, velocities, J, Mbar):
    found = []
    for k in np.argsort(-values.real, kind="stable"):
        if values[k].imag < -1e-9 * max(1.0, abs(values[k])):
            continue
        found.append(Mode(pole=complex(values[k]), tcp_share=tcp_share(velocities[:, k], J, Mbar)))
    return found


def tcp_modes(modes: Sequence[Mode], by: str = "share") -> list[Mode]:
    """The TCP's oscillations, slowest decay first: complex pairs damped below
    OSCILLATION_ZETA that carry most of their kinetic energy at the TCP (``by``
    "share") or whose pole the TCP stiffness moves (``by`` "stiffness",
    with_stiffness_exponents' modes)."""
    moves = {"share": lambda mode: mode.moves_tcp, "stiffness": lambda mode: mode.set_by_stiffness}[by]
    return [mode for mode in modes if moves(mode) and mode.pole.imag > 0 and mode.zeta < OSCILLATION_ZETA]
