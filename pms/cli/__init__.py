"""The ``pms`` command line: ``main`` (the dispatch), ``commands`` (one module per command),
``arguments`` (shared options), ``files`` (inputs and outputs), ``formats`` (the outputs of a
result), ``excitation`` (``pms frf``'s flags to an excitation), ``console`` (stderr lines)."""
