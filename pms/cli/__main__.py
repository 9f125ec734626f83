"""``python -m pms.cli``: the ``pms`` command."""

import sys

from pms.cli.main import main  # a Ctrl-C while this imports exits 130 (pms.cli.main sets that up)

if __name__ == "__main__":
    sys.exit(main())
