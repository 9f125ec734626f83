"""The ``pms`` command line: ``main`` (solve, crosscheck, validate and the dispatch),
``arguments`` (shared options), ``files`` (inputs and outputs), ``commands`` (one module per
other command)."""
