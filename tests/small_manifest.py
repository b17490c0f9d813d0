"""Manifests of the reproduction for tests: ``manifest_with`` changes fields of
MANIFEST's sections by name, and SMALL is the small reproduction the end-to-end
tests run (one map per map study, E3 on the ideal platform, cut short by ``quick``,
the hardware-region study on one grid point; without the storage balance's runs, the
damping designs, the contact and the stack sections, which tests/test_reproduce_passivity.py,
test_reproduce_damping_design.py, test_reproduce_contact.py and test_reproduce_stack.py run)."""

import dataclasses

from wbimp_drake.studies.reproduce import MANIFEST


def manifest_with(base=MANIFEST, **changes):
    """``base`` with ``changes``: a mapping changes those fields of that section
    (``experiments={"platforms": ("ideal",)}``), any other value replaces the field."""
    fields = {name: dataclasses.replace(getattr(base, name), **value) if isinstance(value, dict)
              else value for name, value in changes.items()}
    return dataclasses.replace(base, **fields)


SMALL = manifest_with(
    fig4={"labels": ("K_1",)},
    justin_maps={"run_postures": ()},
    experiments={
        "experiments": tuple(e for e in MANIFEST.experiments.experiments
                             if e.scenario == "justin_e3.yaml"),
        "platforms": ("ideal",), "e1_durations": (), "e3_touches": (), "mutations": (),
    },
    lag_maps={"labels": ("lag_20_delay_0.2",)},
    hardware_region={"quick_bandwidths": (20.0,), "quick_delays": (0.0,)},
    sections=tuple(section for section in MANIFEST.sections
                   if section not in ("passivity", "damping_design", "contact", "stack")),
)
