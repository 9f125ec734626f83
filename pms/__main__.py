"""``python -m pms``: the ``pms`` command (as ``python -m pms.cli``)."""

from pms.cli.main import run  # a Ctrl-C while this imports exits 130 (pms.cli.main sets that up)

if __name__ == "__main__":
    run()
