"""``pms`` subcommands that run MuJoCo: mjcf, crosscheck, simulate (placeholder, being built)."""


def add_commands(sub, common) -> None:
    """Register the MuJoCo subcommands on the ``pms`` parser's subparsers ``sub``;
    ``common(p)`` adds MODEL, --case, --strut and --rotational to a subparser."""
