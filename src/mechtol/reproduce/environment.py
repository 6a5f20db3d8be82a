"""The arithmetic behind a reproduction: library versions and the CPU's kernels.

``mechtol reproduce`` regenerates its files byte for byte on the same platform. Elsewhere
the last digits may differ: OpenBLAS picks its kernels by CPU (AVX2, AVX-512, ...), and
numpy dispatches its vector loops by CPU as well, so a dot product may sum in another
order; and mechtol's batch solver builds its vectorised step for the CPU's x86-64 level (its
sin and cos from glibc's libmvec differ between levels by an ULP or so). Quantities that are
exact to rounding then agree to ~1e-12; those that stop at a
solver's tolerance (the FE equilibrium, an IPOPT optimum) to ~1e-7; and finite differences
with steps near the rounding limit (Table 5.2's 0.001 um column) are noise by design.
:func:`environment` records what produced a folder of results, so such a difference can
be traced to the platform and not mistaken for a change of the code.

>>> env = environment()
>>> sorted(env["versions"]) == sorted(PACKAGES)
True
"""

from __future__ import annotations

import ctypes
import os
import platform
import sys
from importlib import metadata
from pathlib import Path

__all__ = ["environment", "reference_platform", "PACKAGES", "REFERENCE", "PLATFORM_VARIABLE"]

#: the libraries whose arithmetic reaches the results
PACKAGES = ("mechtol", "casadi", "numpy", "scipy", "matplotlib")
#: the platform the committed results/ were written on: x86-64 at level v3 (AVX2, FMA), numpy's
#: loops at X86_V3, OpenBLAS's Haswell kernels, mechtol's step built for x86-64-v3
REFERENCE = "x86-64-v3"
#: set to "native" to reproduce with this machine's own kernels; the command sets it to the
#: reference when it runs itself pinned
PLATFORM_VARIABLE = "MECHTOL_REPRODUCE_PLATFORM"
_PINS = ("NPY_DISABLE_CPU_FEATURES", "OPENBLAS_CORETYPE", "MECHTOL_ISA")


def reference_platform(environ=None) -> dict | None:
    """The environment variables that make this machine compute as the :data:`REFERENCE` platform
    (numpy's dispatch above X86_V3 disabled, OpenBLAS's Haswell kernels, the step at x86-64-v3),
    or None where that is not to be done: not Linux on x86-64, a CPU without AVX2 and FMA (it cannot
    run those kernels), one of the variables set to another value (by the user), an earlier pinning, or
    ``MECHTOL_REPRODUCE_PLATFORM=native``. Only features the CPU has are disabled (numpy refuses
    to disable others).

    >>> reference_platform({"MECHTOL_REPRODUCE_PLATFORM": "native"}) is None
    True
    """
    environ = dict(os.environ if environ is None else environ)
    if environ.get(PLATFORM_VARIABLE):
        return None
    if platform.system() != "Linux" or platform.machine() not in ("x86_64", "AMD64"):
        return None
    try:
        from numpy._core import _multiarray_umath as umath
    except ImportError:
        return None
    found = getattr(umath, "__cpu_features__", {})
    dispatch = list(getattr(umath, "__cpu_dispatch__", []))
    if not (found.get("X86_V3") or (found.get("AVX2") and found.get("FMA3"))) or "X86_V3" not in dispatch:
        return None
    above = dispatch[dispatch.index("X86_V3") + 1:]
    pins = {"OPENBLAS_CORETYPE": "Haswell", "MECHTOL_ISA": REFERENCE, PLATFORM_VARIABLE: REFERENCE}
    disable = [f for f in above if found.get(f)]
    if disable:
        pins["NPY_DISABLE_CPU_FEATURES"] = " ".join(disable)
    # a variable the user set to something else is the user's choice; one already set to the pin's
    # value (a machine whose environment sets OPENBLAS_CORETYPE=Haswell) is no reason to leave the
    # others unpinned, which let numpy run its AVX-512 kernels and the step build for x86-64-v4
    if any(environ.get(v) and environ[v] != pins.get(v) for v in _PINS):
        return None
    return pins


def environment() -> dict:
    """Python, the versions of ``PACKAGES``, the machine, numpy's CPU features and each
    bundled OpenBLAS's build and the kernel it chose here (``None`` where not found)."""
    return {
        "python": platform.python_version(),
        "machine": platform.machine(),
        "system": platform.system(),
        "versions": {name: _version(name) for name in PACKAGES},
        "numpy_cpu_features": _numpy_features(),
        "blas": {name: _blas(name) for name in ("numpy", "scipy")},
        "batch_step": _batch_step(),
    }


def _batch_step() -> dict:
    """How mechtol's batch solver runs its step here: vectorised for an x86-64 level (``MECHTOL_ISA``
    fixes it) by which compiler, or the scalar path."""
    from ..solver.kernels import compiler, compiler_version, isa_level

    cc = compiler()
    return {"compiler": None if cc is None else compiler_version(cc), "isa": isa_level() if cc else None}


def _version(name: str) -> str | None:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def _numpy_features() -> list[str]:
    """The optional CPU features numpy dispatches to on this machine (as numpy.show_runtime)."""
    try:
        from numpy._core import _multiarray_umath as umath
    except ImportError:          # numpy < 2
        return []
    found = getattr(umath, "__cpu_features__", {})
    return [f for f in getattr(umath, "__cpu_dispatch__", []) if found.get(f)]


def _blas(package: str) -> dict | None:
    module = sys.modules.get(package) or __import__(package)
    config = getattr(getattr(module, "__config__", None), "CONFIG", {})
    blas = config.get("Build Dependencies", {}).get("blas")
    if not blas:
        return None
    return {"name": blas.get("name"), "version": blas.get("version"), "kernel": _kernel(module)}


def _kernel(module) -> str | None:
    """The core OpenBLAS chose at run time (``openblas_get_corename``), from the wheel's library."""
    libs = Path(module.__file__).resolve().parent.parent / f"{module.__name__}.libs"
    for lib in sorted(libs.glob("*openblas*")):
        try:
            handle = ctypes.CDLL(str(lib))
        except OSError:
            continue
        for symbol in ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename", "openblas_get_corename"):
            get = getattr(handle, symbol, None)
            if get is not None:
                get.restype = ctypes.c_char_p
                return get().decode()
    return None
