"""``python -m pitchbot``: the same as the ``pitchbot`` command."""

import sys

from pitchbot.cli import main

if __name__ == "__main__":
    sys.exit(main())
