"""Plants $MECHTOL_PLANT's bug in every Python process started with this folder on PYTHONPATH
(tests/mutants/run.py puts it there): subprocesses of the tests run the planted code too."""

import os
import sys

if os.environ.get("MECHTOL_PLANT"):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    import plant  # noqa: E402

    plant.from_environment()
