"""The error every user mistake raises (also importable as ``pms_analytic.model.model.ModelError``)."""


class ModelError(ValueError):
    """A model file, an option or a model built in code that cannot be used, with one line
    that names the file, the table and the key (or the option)."""
