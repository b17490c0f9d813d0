"""The public API's docstrings (wbimp_drake/__init__.py): numpydoc sections on every
exported name, and their Examples run as doctests."""

import doctest
import inspect
import time

import pytest

import wbimp_drake

# The sections every exported name's docstring has; a function with parameters also
# documents them, and one that returns something its return.
SECTIONS = ("Examples\n--------",)
OPTIONS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def _docstring(name):
    return inspect.cleandoc(getattr(wbimp_drake, name).__doc__ or "")


def _takes_arguments(name):
    value = getattr(wbimp_drake, name)
    return inspect.isfunction(value) and any(
        p.kind is not p.VAR_KEYWORD for p in inspect.signature(value).parameters.values())


@pytest.mark.parametrize("name", wbimp_drake.__all__)
def test_every_public_name_has_numpydoc_sections(name):
    text = _docstring(name)
    missing = [section.split()[0] for section in SECTIONS if section not in text]
    if _takes_arguments(name) and "Parameters\n----------" not in text:
        missing.append("Parameters")
    if inspect.isfunction(getattr(wbimp_drake, name)) and "Returns\n-------" not in text:
        missing.append("Returns")
    assert missing == [], f"{name}'s docstring lacks {', '.join(missing)}"


def test_the_examples_run(capsys):
    finder = doctest.DocTestFinder(recurse=False)
    runner = doctest.DocTestRunner(optionflags=OPTIONS)
    start = time.perf_counter()
    tests = [test for name in wbimp_drake.__all__
             for test in finder.find(getattr(wbimp_drake, name), name, globs={})]
    assert len(tests) == len(wbimp_drake.__all__)
    for test in tests:
        runner.run(test)
    results = runner.summarize(verbose=False)
    report = capsys.readouterr().out
    assert results.failed == 0, report
    assert results.attempted >= 3 * len(tests)
    with capsys.disabled():  # the time they take, to keep them short (a few seconds)
        print(f"\n{results.attempted} examples of {len(tests)} names in "
              f"{time.perf_counter() - start:.1f} s")


def test_a_wrong_example_fails():
    def documented():
        """
        >>> 1 + 1
        3
        """

    (test,) = doctest.DocTestFinder().find(documented, "documented", globs={})
    runner = doctest.DocTestRunner(optionflags=OPTIONS)
    runner.run(test, out=lambda text: None)
    assert runner.summarize(verbose=False).failed == 1
