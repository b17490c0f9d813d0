"""wbimp_drake.common.templates: a template's module from the caller's frame, as
inspect.stack() finds it, without reading the stack."""

import inspect

import numpy as np
import pytest

from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import BasicVector_, LeafSystem_

from wbimp_drake.common import templates
from wbimp_drake.common.templates import TemplateSystem


def test_the_module_is_the_one_inspect_finds():
    def as_pydrake_asks():  # pydrake calls it from a function of its own: two frames up
        return templates.module_from_stack(), inspect.getmodule(inspect.stack()[1][0])

    ours, inspects = as_pydrake_asks()
    assert ours is inspects and ours.__name__ == __name__


def test_a_template_is_defined_and_converted_without_reading_the_stack(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("inspect.stack() was called")

    monkeypatch.setattr(inspect, "stack", refuse)

    @TemplateSystem.define("Doubler_")
    def Doubler_(T):
        class Impl(LeafSystem_[T]):
            def _construct(self, converter=None):
                LeafSystem_[T].__init__(self, converter=converter)
                self.DeclareVectorInputPort("u", 1)
                self.DeclareVectorOutputPort("y", 1, self._calc)

            def _construct_copy(self, other, converter=None):
                Impl._construct(self, converter=converter)

            def _calc(self, context, output: BasicVector_[T]):
                output.SetFromVector(2 * self.get_input_port().Eval(context))

        return Impl

    assert Doubler_._scope.__name__ == __name__
    system = Doubler_[float]().ToAutoDiffXd()  # the instantiation pydrake adds methods to
    context = system.CreateDefaultContext()
    system.get_input_port().FixValue(context, np.array([AutoDiffXd(1.5, [1.0])]))
    (y,) = system.get_output_port().Eval(context)
    assert y.value() == pytest.approx(3.0) and y.derivatives()[0] == pytest.approx(2.0)
