"""The quasi-static solution: geometry and the dead-weight static step (``assembly``), the
kinematics (``paper``, ``exact``), Newton and the range iteration (``newton``), the batch over
designs x cases (``batch``), one model's analysis (``analysis``) and the compiled kernels
(``compiled``)."""
