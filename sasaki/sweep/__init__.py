"""Parameter sweeps: many scenarios on a process pool or Dask, into a resumable Parquet store.

``sasaki sweep SPEC.toml --out DIR`` (:func:`run`) runs the points of a spec
(:mod:`sasaki.sweep.spec`: a base scenario, grid axes or random sampling),
each one every nominal's boundary problem and tracking run
(:mod:`sasaki.sweep.point`), on a ``concurrent.futures`` executor
(:mod:`sasaki.sweep.run`), and stores one Parquet part per finished batch
(:mod:`sasaki.sweep.store`); :func:`load` reads the results as a pandas
DataFrame.  Needs the extra ``[sweep]`` (pandas, pyarrow, tqdm,
dask[distributed]); the spec's parser and the point runner need only the core.
"""
from __future__ import annotations

from .point import columns, run_point
from .run import run
from .spec import DERIVED, SpecError, SweepSpec, apply_point, load_spec, loads_spec
from .store import StoreError, load

__all__ = ["run", "load", "load_spec", "loads_spec", "SweepSpec", "SpecError", "StoreError",
           "DERIVED", "apply_point", "run_point", "columns", "EXTRA_HINT"]

#: what to install when the extra is missing
EXTRA_HINT = "sasaki sweep needs the extra [sweep]: pip install 'sasaki[sweep]'"
