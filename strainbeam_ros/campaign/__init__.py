"""Load campaigns: matrices of static, transient and flutter cases run on
Dask, with envelopes and correlated-load plots (docs/campaigns.md).

Modules: ``spec`` (the campaign file), ``cases`` (case expansion and key
path overrides), ``gusts`` (the CS-25.341(a) discrete gust), ``quantities``
(what is monitored at a station), ``runner`` (one case, the only module
that calls the solver), ``store`` (journal, Parquet table, series),
``driver`` (the Dask driver with resume), ``envelope`` (envelope table,
convex hull, potato plots).  Plain Python with dask, pyarrow and
matplotlib; no ROS.
"""
