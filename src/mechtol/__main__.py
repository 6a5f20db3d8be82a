import sys

try:             # the command line's own handling of Ctrl-C starts inside main: before it, say it here
    from .cli import main
except KeyboardInterrupt:
    print("mechtol: interrupted", file=sys.stderr)
    sys.stderr.flush()
    import os

    os._exit(130)       # as mechtol.cli does: never counted as unhandled at the interpreter's shutdown

sys.exit(main())
