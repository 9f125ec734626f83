"""One module per ``pms`` command beyond solve, crosscheck and validate, each with
``add_command(sub)``."""
