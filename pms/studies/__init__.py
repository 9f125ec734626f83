"""Design studies: the sweep over designs (``sweep``) and its worker pool (``parallel``)."""
