import sys

try:             # the command line's own handling of Ctrl-C starts inside main: before it, say it here
    from .cli import main
except KeyboardInterrupt:
    print("mechtol: interrupted", file=sys.stderr)
    sys.exit(130)

sys.exit(main())
