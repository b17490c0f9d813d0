"""The closed loop broken at some output ports, and its linearization over the grid.

Breaking the loop at a set of output ports (the controller's, for the sampled-data
verdicts; the admittance's outputs the platform reads, for the delay margins)
makes its destinations read one exported input u, and exports the sources as one
output y: the unbroken loop is u = y. ``Linearize`` of the broken Diagram gives
(A, B, C, D) at the closed loop's rest state, and, as for the continuous pole map
(analysis/polemap.py), every one of them is affine in the admittance parameters.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from pydrake.systems.framework import DiagramBuilder, InputPort, OutputPort, System
from pydrake.systems.primitives import Demultiplexer, Linearize, Multiplexer

from wbimp_drake.loop.closed_loop import ClosedLoopSystems, add_closed_loop
from wbimp_drake.analysis.admittance_sweep import AdmittanceSweep

# Where a loop is broken: (source output port, the input ports it feeds that are cut).
Cut = tuple[OutputPort, list[InputPort]]


def _break_connections(builder, cuts):
    """Breaks the loop: each destination of ``cuts`` reads the exported input "u"
    instead of its source, and the sources are exported as the output "y".

    ``cuts`` is a list of (source output port, its destination input ports to cut);
    u and y stack the sources in that order.
    """
    sizes = [source.size() for source, _ in cuts]
    demux = builder.AddNamedSystem("u_break", Demultiplexer(sizes))
    mux = builder.AddNamedSystem("y_break", Multiplexer(sizes))
    for k, (source, destinations) in enumerate(cuts):
        for destination in destinations:
            builder.Disconnect(source, destination)
            builder.Connect(demux.get_output_port(k), destination)
        builder.Connect(source, mux.get_input_port(k))
    return builder.ExportInput(demux.get_input_port(), "u"), builder.ExportOutput(
        mux.get_output_port(), "y"
    )


def destinations(builder: DiagramBuilder, source: OutputPort,
                 within: System | None = None) -> list[InputPort]:
    """The input ports that output port ``source`` feeds (only of ``within``, if given)."""
    found = []
    for (system, index), (origin, origin_index) in builder.connection_map().items():
        if origin is source.get_system() and origin_index == source.get_index():
            if within is None or system is within:
                found.append(system.get_input_port(index))
    return found


def controller_cuts(builder: DiagramBuilder, systems: ClosedLoopSystems) -> list[Cut]:
    """The sampled controller's outputs, as on the robot: tau_virt and tau_q."""
    controller = systems.controller
    ports = (controller.get_tau_virt_output_port(), controller.get_tau_q_output_port())
    return [(port, destinations(builder, port)) for port in ports]


class BrokenLoop:
    """The scenario's closed loop broken at some output ports, linearized at rest.

    ``u`` is what the cut destinations read and ``y`` what the sources give, so the
    unbroken loop is u = y: A_closed = A + B (I - D)^-1 C (checked at construction
    against ``sweep``'s own linearization). Same state vector and parameters as
    ``sweep`` (an AdmittanceSweep), so its pole filter applies.
    """

    def __init__(self, sweep: AdmittanceSweep,
                 make_cuts: Callable[[DiagramBuilder, ClosedLoopSystems], list[Cut]] = controller_cuts):
        self.sweep = sweep
        builder = DiagramBuilder()
        self.systems = add_closed_loop(builder, scenario=sweep.scenario)
        cuts = make_cuts(builder, self.systems)
        self.sizes = [source.size() for source, _ in cuts]
        self._source_names = [(s.get_system().get_name(), s.get_name()) for s, _ in cuts]
        self._u, self._y = _break_connections(builder, cuts)
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        full = sweep.context.get_continuous_state_vector().CopyToVector()
        if full.size != self.context.get_continuous_state_vector().size():
            raise RuntimeError("the broken loop's state differs from the closed loop's")
        self.context.SetContinuousState(full)  # same systems, added in the same order
        self.diagram.get_input_port(self._u).FixValue(self.context, self._equilibrium_u())
        self._admittance = self.systems.admittance.GetMyMutableContextFromRoot(self.context)
        self._controller = self.systems.controller.GetMyMutableContextFromRoot(self.context)
        self._check_closure()

    def _equilibrium_u(self):
        """The sources' values in the closed loop at rest: what the cut inputs read there."""
        loop, values = self.sweep.loop, []
        for system_name, port_name in self._source_names:
            system = loop.diagram.GetSubsystemByName(system_name)
            port = system.GetOutputPort(port_name)
            values.append(port.Eval(system.GetMyContextFromRoot(self.sweep.context)))
        return np.concatenate(values)

    def set_point(self, m_adm: float, d_adm: float, compensation: bool) -> None:
        """As AdmittanceSweep.set_point, in the broken loop's context."""
        sweep = self.sweep
        self.systems.admittance.set_mass(self._admittance, m_adm * sweep.mass_ratio)
        self.systems.admittance.set_damping(self._admittance, d_adm * sweep.damping_ratio)
        self.systems.controller.set_compensation(self._controller, compensation)

    def linearize_at(self, m_adm: float, d_adm: float, compensation: bool,
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C, D) of the broken loop at one point."""
        self.set_point(m_adm, d_adm, compensation)
        linear = Linearize(
            self.diagram,
            self.context,
            input_port_index=self._u,
            output_port_index=self._y,
            equilibrium_check_tolerance=1e-6,
        )
        return linear.A(), linear.B(), linear.C(), linear.D()

    def _check_closure(self):
        admittance = self.sweep.scenario.admittance
        m, d = float(admittance.mass[0]), float(admittance.damping[0])
        A, B, C, D = self.linearize_at(m, d, True)
        expected = self.sweep.linearize_at(m, d, True)
        error = np.abs(close_loop(A, B, C, D) - expected).max()
        if error > 1e-8 * max(1.0, np.abs(expected).max()):
            raise RuntimeError(f"the broken loop does not close to the loop (error {error:.2e})")


def close_loop(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray) -> np.ndarray:
    """The continuous loop u = y of a broken loop: A + B (I - D)^-1 C (batched)."""
    eye = np.eye(D.shape[-1])
    return A + B @ np.linalg.solve(eye - D, C)


def affine_rows(linearize_at: Callable[[float, float], Sequence[np.ndarray]],
                m_values: Sequence[float], d_range: tuple[float, float],
                uses_inertia: bool) -> list[tuple[list[np.ndarray], list[np.ndarray]]]:
    """For each m: (X0, X1) with X(m, d) = X0 + d X1, for a tuple of matrices X.

    As ``AdmittanceSweep.row_models``: every matrix of the broken loop is
    affine in (1/m, d/m) unless the controller models the base with M_adm; then one
    linearization per m and a d-slope that scales as 1/m. Checked against fresh
    linearizations.
    """
    m_values = np.asarray(m_values, dtype=float)
    d1, d2 = float(min(d_range)), float(max(d_range))
    d2 = d2 if d2 > d1 else d1 + 1.0
    d_check = 0.5 * (d1 + d2) + 0.1 * (d2 - d1)
    if not uses_inertia:
        X11, X21, X12 = linearize_at(1.0, 1.0), linearize_at(0.5, 0.5), linearize_at(1.0, 2.0)
        P = [b - a for a, b in zip(X11, X21)]
        Q = [b - a for a, b in zip(X11, X12)]
        X0 = [a - p - q for a, p, q in zip(X11, P, Q)]
        m_c = float(np.sqrt(m_values[0] * m_values[-1]))
        _check([x + p / m_c + q * d_check / m_c for x, p, q in zip(X0, P, Q)],
               linearize_at(m_c, d_check))
        return [([x + p / m for x, p in zip(X0, P)], [q / m for q in Q]) for m in m_values]
    m_ref = m_values[0]
    X_ref = linearize_at(m_ref, d1)
    slope_ref = [(b - a) / (d2 - d1) for a, b in zip(X_ref, linearize_at(m_ref, d2))]
    rows = []
    for k, m in enumerate(m_values):
        X1 = X_ref if k == 0 else linearize_at(m, d1)
        slope = [s * (m_ref / m) for s in slope_ref]
        if k in (0, m_values.size - 1):
            _check([x + (d_check - d1) * s for x, s in zip(X1, slope)], linearize_at(m, d_check))
        rows.append(([x - d1 * s for x, s in zip(X1, slope)], slope))
    return rows


def stacked_over_d(rows: Sequence[tuple[list[np.ndarray], list[np.ndarray]]],
                   d_values: np.ndarray) -> list[np.ndarray]:
    """Each matrix X0 + d X1 of affine_rows' ``rows``, stacked over the grid (the rows'
    m-major, then ``d_values``): one array of shape (len(rows) * d_values.size, ...) each."""
    stacks = []
    for k in range(len(rows[0][0])):
        X0 = np.stack([x0[k] for x0, _ in rows])[:, None]
        X1 = np.stack([x1[k] for _, x1 in rows])[:, None]
        X = X0 + d_values[None, :, None, None] * X1
        stacks.append(X.reshape((-1,) + X.shape[2:]))
    return stacks


def _check(model, fresh):
    for X, Y in zip(model, fresh):
        error = np.abs(X - Y).max() / max(1.0, np.abs(Y).max())
        if error > 1e-9:
            raise RuntimeError(
                f"the broken loop is not affine in the admittance here (relative error "
                f"{error:.2e}); use --exact"
            )
