"""Parameter sweeps: many independent runs on all local cores or on a Dask cluster.

* :func:`load` reads a sweep file (``docs/sweeps.md``), :func:`run_sweep` runs it into a
  folder, :func:`open_dataset` opens its ``dataset.nc``.
* ``sheetfold sweep SWEEP.toml [--out DIR] [--scheduler tcp://HOST:PORT]`` on the command line.

Each case is identified by a hash of its resolved configuration and the package version
(:func:`case_id`); its outputs go to ``DIR/cases/<id>/``.
"""

from .cases import FAILED, FINAL, case_id
from .engine import SweepReport, run_sweep
from .results import open_dataset
from .spec import SweepError, SweepSpec, load, parse

__all__ = ["FAILED", "FINAL", "SweepError", "SweepReport", "SweepSpec", "case_id", "load",
           "open_dataset", "parse", "run_sweep"]
