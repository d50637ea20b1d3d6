"""The paper's reproduction: seeded ensembles on Dask, HDF5 records, figures, claims table.

``vertex-env reproduce --quick`` (or ``--paper``, part by part with ``--only``) runs it end to
end; the README's "Reproducing the paper" says what each part measures and costs, and
docs/model.md what is simulated. The pieces, each usable on its own:

``spec``      what to run: ``RunSpec`` (one seeded run and its record/snapshot/profile steps),
              ``RunSet`` (the runs of one HDF5 file), the parts and presets tiny / quick / paper.
``record``    one run on a worker: ``run_one(spec)`` steps, records, snapshots, checkpoints.
``state``     run states on disk (mid-run checkpoints, end states): npz, checksummed, no pickle.
``ensemble``  ``ensemble_client`` (local cluster or ``--scheduler``, TLS) and ``run_ensemble``.
``store``     the HDF5 layout: ``write_run`` (and extending), ``plan``, ``read_runs``.
``analysis``  means with intervals, the arrest test, pooled profiles, the zeta_c(p0) scan.
``draw``      a stored snapshot drawn with matplotlib (no simulation needed).
``figures``   Figs. 1b, 1c, 2, 3, 4, 5b, the phase diagram and the set-C scan, from the files.
``claims``    the paper's qualitative claims, each with a fixed criterion, as a markdown table.

Nothing here edits the simulator or the observables; the model and thresholds are never tuned
to make a claim pass.
"""
from .analysis import mean_series, pool_profiles, zetac_scan
from .ensemble import ensemble_client, run_ensemble
from .record import run_one
from .spec import FIG2_SETS, PARTS, PRESETS, RunSet, RunSpec, make_run, part_set, preset_sets
from .store import read_runs

__all__ = ["FIG2_SETS", "PARTS", "PRESETS", "RunSet", "RunSpec", "make_run", "part_set",
           "preset_sets", "run_one", "ensemble_client", "run_ensemble", "read_runs",
           "mean_series", "pool_profiles", "zetac_scan"]
