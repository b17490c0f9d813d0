"""The public API (wbimp_drake/__init__.py) and the README's own-Diagram example."""

import contextlib
import io
import re
from pathlib import Path

import numpy as np
import pytest

from pydrake.systems.primitives import Linearize

import wbimp_drake

README = Path(__file__).parents[1] / "README.md"
EXAMPLE_MARKER = "<!-- example: own-diagram -->"


def readme_example():
    """The Python block that follows the marker in the README."""
    text = README.read_text()
    after = text[text.index(EXAMPLE_MARKER) :]
    match = re.search(r"```python\n(.*?)```", after, re.S)
    return match.group(1)


def test_every_public_name_resolves():
    for name in wbimp_drake.__all__:
        assert getattr(wbimp_drake, name) is not None
    assert set(wbimp_drake.__all__) <= set(dir(wbimp_drake))


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'nosuch'"):
        wbimp_drake.nosuch


def test_the_readme_example_wires_its_own_diagram_and_finds_the_papers_poles():
    printed = io.StringIO()
    names = {}
    with contextlib.redirect_stdout(printed):
        exec(compile(readme_example(), "README example", "exec"), names)
    lines = printed.getvalue().replace("\n ", " ").splitlines()
    assert [line.split(":")[0] for line in lines] == ["compensation True", "compensation False"]
    # Without compensation, K = 1, m_adm = d_adm = 0.1: the unstable pair of Sect. 3.5.
    assert "0.357+1.308j" in lines[1].replace(" ", "")
    # With compensation, no pole of the user's own Diagram has a positive real part.
    diagram, context, imp = names["diagram"], names["context"], names["imp"]
    imp.set_compensation(imp.GetMyMutableContextFromRoot(context), True)
    poles = np.linalg.eigvals(Linearize(diagram, context).A())
    assert poles.real.max() <= 1e-9
    assert np.sum(np.abs(poles) < 1e-9) == 2  # the structural null-space pair
