"""The paper's reproduction: seeded ensembles on Dask, HDF5 records, figures, claims table.

``vertex-env reproduce --quick`` (or ``--paper``) runs it end to end; docs/reproducing.md says
what it measured. The pieces, each usable on its own:

``spec``      what to run: ``RunSpec`` (one seeded run and its record/snapshot/profile steps),
              ``RunSet`` (the runs of one HDF5 file), the presets quick / paper / tiny.
``record``    one run on a worker: ``run_one(spec)`` steps, records, snapshots, checkpoints.
``ensemble``  ``ensemble_client`` (local cluster or ``--scheduler``) and ``run_ensemble``.
``store``     the HDF5 layout: ``write_run``, ``completed``, ``read_runs`` (``RunData``).
``analysis``  averages over runs, pooled defect profiles, the phase grid and zeta_c(p0).
``draw``      a stored snapshot drawn with matplotlib (no simulation needed).
``figures``   Figs. 1b, 1c, 2, 3, 4, 5b and the phase diagram, from the files only.
``claims``    the paper's qualitative claims, each with a fixed criterion, as a markdown table.

Nothing here edits the simulator or the observables; the model and thresholds are never tuned
to make a claim pass.
"""
from .analysis import mean_series, phase_grid, pool_profiles
from .ensemble import ensemble_client, run_ensemble
from .record import run_one
from .spec import FIG2_SETS, PRESETS, RunSet, RunSpec, make_run, preset_sets
from .store import read_runs

__all__ = ["FIG2_SETS", "PRESETS", "RunSet", "RunSpec", "make_run", "preset_sets", "run_one",
           "ensemble_client", "run_ensemble", "read_runs", "mean_series", "pool_profiles",
           "phase_grid"]
