"""The model: its data (``model``), the files it is read from and written to (``reader``,
``writer``, ``measured``, ``study``), the spring laws (``curves``, ``fit``), units, options,
tolerances, rotations, requirements, designs and the result records.  No solver here: this is
all that ``pms_mujoco`` may use of ``pms_analytic``."""
