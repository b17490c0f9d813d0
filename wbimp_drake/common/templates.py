"""pydrake's TemplateSystem, with the module of a template found from the caller's frame.

pydrake names the module of each template, and of the ``ToScalarType`` methods it adds
to every instantiation, by ``inspect.getmodule(inspect.stack()[2][0])``.
``inspect.stack()`` reads the source of every frame of the stack and scans
``sys.modules`` once per frame (CPython issue 92041): under a deep stack (an import
inside a test runner) the closed loop's systems took about 4 s of CPU to define, twice
what the rest of a refused ``wbimp polemap`` costs. The caller's frame names its
module in its globals; the systems of the loop import TemplateSystem from here, so
the cheap lookup is in place before their first template is defined.
"""

import sys
import types

from pydrake.common import cpp_template
from pydrake.systems import scalar_conversion
from pydrake.systems.scalar_conversion import TemplateSystem

__all__ = ["TemplateSystem", "module_from_stack"]


def module_from_stack(frame: int = 2) -> types.ModuleType | None:
    """The module of the function ``frame`` calls up the stack (0: this one), as
    ``inspect.getmodule(inspect.stack()[frame][0])`` finds it, without reading the stack."""
    return sys.modules.get(sys._getframe(frame).f_globals.get("__name__"))


# scalar_conversion imported the name from cpp_template: both are replaced.
cpp_template._get_module_from_stack = module_from_stack
scalar_conversion._get_module_from_stack = module_from_stack
