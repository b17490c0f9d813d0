"""``wbimp sweep``: pole maps over a list of scenario variants, into one resumable file.

A sweep file (:class:`SweepConfig`, :mod:`.spec`) names a base scenario and a list
of variants, each a list of ``key.path=value`` overrides (as ``wbimp run --set``
takes them). Every variant is resolved and checked in this process before anything
is computed (:mod:`.plan`); the backends (:mod:`.backends`: in-process, a local
process pool, a Dask cluster) then get each variant's resolved scenario as YAML
text, so all of them compute exactly the same thing; variants that resolve to the
same computation (``plan.computation_key``) are computed once and written to each.
Results go to one HDF5 file (:mod:`.store`), written variant by variant under a
lock, with a checksum per variant, so that an interrupted sweep resumes where it
stopped and a damaged or foreign file is refused.
"""

from wbimp_drake.studies.sweep.backends import compute_variant
from wbimp_drake.studies.sweep.plan import SweepPlan, plan_sweep
from wbimp_drake.studies.sweep.run import SweepResult, run_sweep
from wbimp_drake.studies.sweep.spec import SweepConfig, load_sweep_config
from wbimp_drake.studies.sweep.store import FORMAT_VERSION, read_sweep, saved_count

__all__ = [
    "FORMAT_VERSION",
    "SweepConfig",
    "SweepPlan",
    "SweepResult",
    "compute_variant",
    "load_sweep_config",
    "plan_sweep",
    "read_sweep",
    "run_sweep",
    "saved_count",
]
