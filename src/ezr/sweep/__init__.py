"""``ezr sweep``: many walks over a grid of parameters, on Dask (see :mod:`ezr.sweep.spec`)."""
