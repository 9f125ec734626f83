"""Design studies: ``run`` (``run_sweep``: a study's designs in chunks, kept on disk by
``parts`` and summed by ``summary``), ``sweep`` (one chunk solved into its table), ``optimize``
(``optimize``), ``metrics`` (the one set of design metrics) and ``parallel`` (local processes
or Dask).  The public names are re-exported by ``pms``."""

__all__: list[str] = []
