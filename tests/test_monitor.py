"""wbimp_drake.loop.monitor: the Simulator monitor's stop checks and observers."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Integrator

from wbimp_drake.loop.monitor import RunMonitor, port_value


def _ramp():
    """x' = 1 from x(0) = 0: x(t) = t."""
    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantVectorSource([1.0]))
    integrator = builder.AddSystem(Integrator(1))
    builder.Connect(source.get_output_port(), integrator.get_input_port())
    diagram = builder.Build()
    return diagram, integrator


def _simulate(diagram, monitor, end=0.2):
    simulator = Simulator(diagram)
    simulator.get_mutable_integrator().set_maximum_step_size(0.01)
    simulator.set_monitor(monitor)
    simulator.Initialize()
    simulator.AdvanceTo(end)
    return simulator


def test_a_failing_check_stops_the_run_with_its_reason():
    diagram, integrator = _ramp()
    seen = []

    def too_far(context):
        return "x above 0.05" if port_value(integrator.get_output_port(), context)[0] > 0.05 else ""

    def observe(context):
        seen.append(port_value(integrator.get_output_port(), context)[0])

    monitor = RunMonitor(diagram, checks=[too_far], observers=[observe])
    assert not monitor.stopped and math.isnan(monitor.stopped_at)
    simulator = _simulate(diagram, monitor)
    assert monitor.stopped
    assert monitor.because == "x above 0.05"
    assert 0.05 < monitor.stopped_at <= 0.07
    assert simulator.get_context().get_time() == pytest.approx(monitor.stopped_at, abs=0)
    # Checks run first: no observer saw the state that stopped the run.
    assert max(seen) <= 0.05
    assert_allclose(seen[0], 0.0, rtol=0, atol=0)


def test_without_a_failing_check_the_run_goes_on_and_observers_see_every_step():
    diagram, integrator = _ramp()
    seen = []
    monitor = RunMonitor(
        diagram, checks=[lambda context: None],
        observers=[lambda context: seen.append(context.get_time())])
    simulator = _simulate(diagram, monitor, end=0.1)
    assert not monitor.stopped and monitor.because == ""
    assert simulator.get_context().get_time() == pytest.approx(0.1, abs=1e-12)
    assert len(seen) >= 10
    assert np.all(np.diff(seen) > 0)


def test_port_value_reads_the_subsystem_context():
    diagram, integrator = _ramp()
    context = diagram.CreateDefaultContext()
    integrator.set_integral_value(integrator.GetMyMutableContextFromRoot(context), [0.25])
    assert_allclose(port_value(integrator.get_output_port(), context), [0.25], rtol=0, atol=0)
