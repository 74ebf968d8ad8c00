"""``python -m gatherzoo ARGS``: the ``gatherzoo`` console script, :mod:`gatherzoo.commands.cli`."""

import sys

from gatherzoo.commands.cli import main

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
