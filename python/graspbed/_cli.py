"""The ``graspbed`` console script: the library's command line, run in-process."""

import signal
import sys

from . import _graspbed


def main():
    # Ctrl-C ends the command as it ends the native binary: Python's own handler would only
    # raise once the Rust call returned.
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    sys.exit(_graspbed.cli(["graspbed", *sys.argv[1:]]))


if __name__ == "__main__":
    main()
