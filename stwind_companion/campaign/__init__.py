"""Monte-Carlo robustness campaigns and gain tuning on Dask (docs/architecture.md#campaigns).

:mod:`.spec` reads and expands a campaign file, :mod:`.simrun` flies one run on the
in-process simulator, :mod:`.engine` runs them as Dask tasks into a Parquet table
(:mod:`.table`), :mod:`.report` draws the figures, :mod:`.tune` searches gains with
Optuna on small campaigns. Dask, Optuna and pyarrow are the optional extra ``campaign``.
"""
