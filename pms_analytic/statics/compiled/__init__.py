"""The numba kernels of the statics batch: the shared Newton driver (``driver``), the paper
and exact kinematics (``paper``, ``exact``) and the static step (``static``).  Importing this
package does not import numba; its modules do."""
