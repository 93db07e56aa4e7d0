"""``python -m pitchbot`` (and the ``pitchbot`` command): the same as :func:`pitchbot.cli.main`.

:func:`run` imports the CLI inside a ``KeyboardInterrupt`` guard, so that Ctrl-C while the
command starts up (imports, numba's cache) ends with one line and exit code 130, as later on.
"""

import sys


def run() -> int:
    """Run the ``pitchbot`` command line on ``sys.argv[1:]``; returns the exit code."""
    try:
        from pitchbot.cli import main

        return main()  # handles Ctrl-C itself; this guard covers the import and the call
    except KeyboardInterrupt:
        print("pitchbot: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(run())
