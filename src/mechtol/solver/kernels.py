"""The batch solver's compiled code: the Newton step vectorised across samples, and a cache that stays safe.

**The vectorised step.** The per-column step of :mod:`mechtol.solver.batch` is an SX graph: CasADi
generates it as straight-line scalar C (one column per call). :func:`vector_source` rewrites that code
so that the sample index is innermost: each block of :data:`WIDTH` columns is moved from the solver's
column-major arrays into local rows, the graph is evaluated over the block in one loop that the C
compiler vectorises (``#pragma omp simd``: sin, cos, exp ... from glibc's libmvec through their
``declare simd`` variants), and the results are moved back. Every column goes through the same vector
code wherever it sits in a call (the solver pads a call to a whole number of blocks: no scalar
remainder loop), so results do not depend on how the work is split. C99's fmax is written with
compares so that it vectorises with its NaN rule intact; nothing else changes the arithmetic
(``-ffp-contract=off``: no fused multiply-adds). libmvec's functions are within a few ULP of libm's,
so the results agree with the interpreted and the scalar compiled paths to round-off, not bit for bit.

**The walk.** The batch solver's step also comes with the continuation of its failing columns in C
(``_walk_source``, ``mechtol_walk`` in the same library): each column's bisection from the reference
design to its own runs in one lane of the same vector code, the lanes refilled from the queue as their
columns end, with the numpy walk's arithmetic in its order (the same bits as that walk, which stays as
the fallback: tested), and none of its per-trial gathers and scatters.

The code is built for the CPU's x86-64 instruction-set level, chosen at run time (:func:`isa_level`:
v4 with AVX-512, v3 with AVX2 and FMA, v2; ``$MECHTOL_ISA`` fixes it), never ``-march=native``.

**The cache.** A library is kept in :func:`mechtol.solver_options.cache_dir` under a key of its source,
the compiler and its version, the flags and the instruction-set level (a cache shared between machines,
a home folder on a cluster's network disk, never loads code the CPU cannot run), written by atomic
rename, and beside it the SHA-256 of its bytes. The library carries its own identity too: a string
``mechtol-identity:<key>`` compiled into it (the full SHA-256 of the same source and build). Before
loading, the bytes are checked against the checksum and must hold that identity: a library cut short
or damaged (which would take the process down), or a whole and valid library of another model copied
under this one's name (which would be called with the wrong arguments), is rebuilt, with a one-line
notice, and never loaded. A cache location that cannot be used (not a folder, not writable, full) means
building into a temporary folder for this run, removed at exit, with one notice; where nothing can be
built the caller runs interpreted. Temporary files are removed on every way out, a Ctrl-C included.
"""

from __future__ import annotations

import concurrent.futures
import atexit
import ctypes
import hashlib
import logging
import os
import re
import shutil
import signal
import subprocess
import tempfile
import time
from pathlib import Path

import casadi
import numpy as np

from ..solver_options import cache_dir

__all__ = ["WIDTH", "isa_level", "compiler", "compiler_version", "cached_library", "vector_source", "VectorStep",
           "MATH", "histogram"]

logger = logging.getLogger(__name__)

#: columns a block of the vectorised step holds (8 doubles: one AVX-512 vector, two AVX2 ones)
WIDTH = 8
#: the math functions given their SIMD variants (glibc's libmvec), by number of arguments
MATH = {1: ("sin", "cos", "tan", "exp", "log", "asin", "acos", "atan", "sinh", "cosh", "tanh", "erf", "log1p",
            "expm1"), 2: ("pow", "atan2", "fmod")}
#: calls of fewer columns run on one thread (handing a call to the pool costs ~0.1 ms)
THREADED = 4096
#: flags of the vectorised step (besides -march): -fno-math-errno and -fno-trapping-math let sqrt,
#: floor and the compares vectorise (no errno, no trap is ever asked for); -fno-builtin-sin/cos keep
#: the compiler from merging sin and cos into a sincos that has no SIMD variant
VECTOR_FLAGS = ("-O3", "-fopenmp-simd", "-ffp-contract=off", "-fno-math-errno", "-fno-trapping-math",
                "-fno-builtin-sin", "-fno-builtin-cos", "-shared", "-fPIC")
#: x86-64 levels and the CPU features (numpy's names) each needs
LEVELS = (("x86-64-v4", ("AVX512F", "AVX512BW", "AVX512CD", "AVX512DQ", "AVX512VL")),
          ("x86-64-v3", ("AVX", "AVX2", "BMI", "BMI2", "F16C", "FMA3", "LZCNT", "MOVBE")),
          ("x86-64-v2", ("SSE3", "SSSE3", "SSE41", "SSE42", "POPCNT", "CX16")))
_NOTICE: list = []
_VERSIONS: dict = {}


def _cpu_features() -> dict:
    try:
        from numpy._core._multiarray_umath import __cpu_features__
    except ImportError:                    # numpy 1.x
        from numpy.core._multiarray_umath import __cpu_features__
    return dict(__cpu_features__)


def isa_level() -> str | None:
    """The x86-64 level the vectorised code is built for: ``$MECHTOL_ISA`` if set, else the highest
    this CPU runs (None off x86-64: the code is built for the compiler's default target)."""
    if os.environ.get("MECHTOL_ISA"):
        return os.environ["MECHTOL_ISA"]
    if not re.fullmatch(r"x86_64|AMD64", os.uname().machine if hasattr(os, "uname") else ""):
        return None
    features = _cpu_features()
    for level, needs in LEVELS:
        if all(features.get(f) for f in needs):
            return level
    return None


def compiler() -> str | None:
    """The C compiler to use ($MECHTOL_CC, else cc or gcc on the PATH), or None.

    ``MECHTOL_COMPILE=0`` turns compilation off (the interpreted path is used).
    """
    if os.environ.get("MECHTOL_COMPILE", "1") == "0":
        return None
    # every batched call asks (a failing column's bisection makes hundreds): the PATH search, ten
    # stat calls, is done once for each setting of the variables it depends on
    key = (os.environ.get("MECHTOL_CC"), os.environ.get("PATH"))
    if key not in _FOUND:
        _FOUND[key] = next((shutil.which(name) for name in (key[0], "cc", "gcc") if name and shutil.which(name)),
                           None)
    return _FOUND[key]


_FOUND: dict = {}


def compiler_version(cc: str) -> str:
    """The first line of ``cc --version`` (part of every cache key), once per compiler."""
    if cc not in _VERSIONS:
        try:
            out = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=60).stdout
        except (OSError, subprocess.SubprocessError):
            out = ""
        _VERSIONS[cc] = out.splitlines()[0] if out else "unknown"
    return _VERSIONS[cc]


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


#: the prefix of the identity string compiled into every cached library (module docstring)
IDENTITY = b"mechtol-identity:"
_SCRATCH: list = []          # the temporary folder of this run, where the cache cannot be used


def _scratch(folder: Path, why: str) -> Path:
    """This run's temporary folder for compiled code (made once, removed at exit), the cache at
    ``folder`` being unusable for the reason ``why`` (said once)."""
    if not _SCRATCH:
        logger.warning("the cache folder %s cannot be used (%s): compiled code is built in a temporary folder "
                       "for this run (set MECHTOL_CACHE_DIR to a writable folder to keep it)", folder, why)
        scratch = Path(tempfile.mkdtemp(prefix="mechtol-cache-"))
        atexit.register(shutil.rmtree, scratch, ignore_errors=True)
        _SCRATCH.append(scratch)
    return _SCRATCH[0]


_WRITABLE: dict = {}          # folder -> why it cannot be written (None: it can), tried once a run


def _usable(folder: Path) -> str | None:
    """Why ``folder`` cannot hold the cache (None: it can): made if missing (every call: it may have been
    removed since), and written to (once per folder and process: every compile asks)."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        return err.strerror or type(err).__name__
    if folder not in _WRITABLE:
        _WRITABLE[folder] = _probe(folder)
    return _WRITABLE[folder]


def _probe(folder: Path) -> str | None:
    try:
        probe = folder / f".probe.{os.getpid()}.tmp"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as err:
        return err.strerror or type(err).__name__
    return None


def _intact(library: Path, checksum: Path, identity: bytes) -> str | None:
    """What is wrong with a cached library (None: nothing): its bytes against their checksum, and the
    identity it must carry (another model's library, whole and valid, lacks it)."""
    try:
        data = library.read_bytes()
        kept = checksum.read_text().strip()
    except OSError as err:
        return f"was damaged ({'no checksum beside it' if not checksum.exists() else err.strerror})"
    if kept != hashlib.sha256(data).hexdigest():
        return "was damaged (its bytes do not match their checksum)"
    if identity not in data:
        return "is another model's library (it does not carry this model's identity), not loaded"
    return None


def cached_library(name: str, source: bytes, flags: tuple, libs: tuple = ("-lm",)) -> Path | None:
    """The shared library of C ``source``, compiled with ``flags`` once and kept in the cache.

    The key covers the source, the compiler and its version, the flags (the instruction-set level
    among them) and casadi's version; the library carries the key's full hash as its identity. A
    library whose bytes do not match the SHA-256 kept beside it, or that lacks the identity, is not
    loaded but rebuilt (a one-line notice says why). A cache folder that cannot be used: the library
    is built in a temporary folder for this run (one notice). None, with a notice the first time,
    where there is no compiler or compiling fails: the caller runs interpreted.
    """
    cc = compiler()
    if cc is None:
        if not _NOTICE:
            _NOTICE.append(True)
            logger.warning("no C compiler found (or MECHTOL_COMPILE=0): batched solves run interpreted, "
                           "several times slower")
        return None
    # ("identity 1": libraries cached before they carried their identity are never looked for)
    full = hashlib.sha256(source + "\0".join((cc, compiler_version(cc), *flags, *libs, casadi.__version__,
                                               "identity 1")).encode()).hexdigest()
    key, identity = full[:24], IDENTITY + full.encode()
    # the identity, kept in the library (used: never dropped) and searched for in its bytes on load
    source = source + b'\n__attribute__((used)) const char mechtol_identity[] = "' + identity + b'";\n'
    folder = cache_dir()
    why = _usable(folder)
    if why is not None:
        folder = _scratch(folder, why)
    library, checksum = folder / f"{name}_{key}.so", folder / f"{name}_{key}.sha256"
    if library.exists() or library.is_symlink():
        if not library.is_file():       # a folder (or a broken link) where the library belongs: not ours to remove
            folder = _scratch(folder, f"{library.name} there is not a file")
            library, checksum = folder / library.name, folder / checksum.name
        else:
            wrong = _intact(library, checksum, identity)
            if wrong is None:
                return library
            logger.warning("the cached solver %s %s: rebuilt", library, wrong)
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / f"{name}.c"
        src.write_bytes(source)
        partial = folder / f".{library.name}.{os.getpid()}.tmp"
        part_sum = folder / f".{checksum.name}.{os.getpid()}.tmp"
        try:
            _compile([cc, *flags, "-o", str(partial), str(src), *libs])
            part_sum.write_text(_digest(partial))
            os.replace(partial, library)        # atomic: another process may be writing the same
            os.replace(part_sum, checksum)
        except (OSError, subprocess.SubprocessError) as err:
            logger.debug("compiling %s failed: %s", name, err)
            return None
        finally:        # on every way out, a Ctrl-C during the compile included
            partial.unlink(missing_ok=True)
            part_sum.unlink(missing_ok=True)
    return library


def _compile(argv: list[str], timeout: float = 600) -> None:
    """Run the compiler in a process group of its own; on any way out but its end (a Ctrl-C, the
    timeout) the whole group is killed and gone before the caller removes the partial library. Killing
    the compiler driver alone (as subprocess.run does) left its linker running, which wrote the
    library's temporary file again after it had been removed."""
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    try:
        _, err = proc.communicate(timeout=timeout)
    except BaseException:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        proc.wait()
        deadline = time.monotonic() + 2.0
        while time.monotonic() < deadline:        # the driver's children too (reparented, killed with it)
            try:
                os.killpg(proc.pid, 0)
            except (ProcessLookupError, PermissionError):
                break
            time.sleep(0.01)
        raise
    if proc.returncode:
        raise subprocess.CalledProcessError(proc.returncode, argv, stderr=err)


def vector_source(step: casadi.Function, name: str = "mechtol_step") -> bytes | None:
    """C of ``step`` (an SX Function of column vectors) over many columns at once, the sample index
    innermost (module docstring). Each input comes with its column stride: its rows, or 0 for one
    vector shared by every column, read into the block's local rows the same way, so that the
    arithmetic is the same code whichever inputs are shared (none is hoisted out of the loop and
    computed by the scalar libm). None where CasADi's code is not the straight-line kind this
    rewrites (the caller keeps its scalar code)."""
    with tempfile.TemporaryDirectory() as tmp:
        generator = casadi.CodeGenerator("step.c", {"with_header": False})
        generator.add(step)
        generator.generate(tmp + os.sep)
        src = (Path(tmp) / "step.c").read_text()
    start = src.find("static int casadi_f0(")
    end = src.find("  return 0;\n}", start)
    if start < 0 or end < 0 or src.count("static int casadi_f") != 1:
        return None
    head = src[:start]
    head = head[:head.index("/* Configuration")] if "/* Configuration" in head else head
    body = src[src.index("{", start) + 1:end]
    head = re.sub(r"^casadi_real (casadi_\w+\()", r"static inline casadi_real \1", head, flags=re.M)
    # C99's fmax and fmin (the number of the two where one is NaN) with compares, which vectorise
    head = head.replace("return fmax(x, y);", "double m = x > y ? x : y; m = y != y ? x : m; return x != x ? y : m;")
    head = head.replace("return fmin(x, y);", "double m = x < y ? x : y; m = y != y ? x : m; return x != x ? y : m;")
    rows_in = [step.nnz_in(k) for k in range(step.n_in())]
    rows_out = [step.nnz_out(k) for k in range(step.n_out())]

    body = re.sub(r"arg\[(\d+)\]\s*\?\s*arg\[\1\]\[(\d+)\]\s*:\s*0", r"t\1[\2][j]", body)
    body = re.sub(r"if \(res\[(\d+)\]!=0\) res\[\1\]\[(\d+)\]=", lambda m: f"o{m.group(1)}[{m.group(2)}][j]=", body)
    if re.search(r"\barg\[|\bres\[|\bw\[|\biw\[|\bcasadi_f\d", body):
        return None
    simd = "".join(f"#pragma omp declare simd notinbranch\ndouble {fn}({', '.join(['double'] * n)}) "
                   "__attribute__((const, nothrow));\n" for n, fns in MATH.items() for fn in fns)
    ins = ", ".join(f"const double* restrict in{k}" for k in range(step.n_in()))
    outs = ", ".join(f"double* restrict out{k}" for k in range(step.n_out()))
    local = "".join(f"    double t{k}[{n}][{WIDTH}];\n" for k, n in enumerate(rows_in) if n)
    local += "".join(f"    double o{k}[{n}][{WIDTH}];\n" for k, n in enumerate(rows_out) if n)
    load = "".join(f"    for (long j = 0; j < {WIDTH}; j++) for (long r = 0; r < {n}; r++) "
                   f"t{k}[r][j] = in{k}[(b + j) * stride[{k}] + r];\n" for k, n in enumerate(rows_in) if n)
    store = "".join(f"    for (long j = 0; j < {WIDTH}; j++) for (long r = 0; r < {n}; r++) "
                    f"out{k}[(b + j) * {n} + r] = o{k}[r][j];\n" for k, n in enumerate(rows_out) if n)
    kernel = f"""
/* the step for n columns (n a multiple of {WIDTH}), column-major in (input k's columns stride[k]
   apart: its rows, or 0 where it is shared) and out: each block of {WIDTH} columns is moved into
   local rows, computed with the sample innermost, and moved back */
void {name}(long n, const long* stride, {ins}, {outs}) {{
  for (long b = 0; b < n; b += {WIDTH}) {{
{local}{load}    #pragma omp simd simdlen({WIDTH})
    for (long j = 0; j < {WIDTH}; j++) {{
{body}
    }}
{store}  }}
}}
"""
    if _walks(step):
        kernel += _newton_source(body, rows_in, rows_out, local, load, store)
        kernel += _walk_source(body, rows_in, rows_out)
    return (head.replace("#include <math.h>", "#include <math.h>\n" + simd, 1) + kernel).encode()


#: the step ``_walk_source`` drives: the batch solver's (mechtol.solver.batch._step_function)
WALK_INPUTS = ("X", "q", "U", "U_pred", "U_ref", "scale", "sense")
WALK_OUTPUTS = ("U_next", "y", "check")


def _walks(step: casadi.Function) -> bool:
    """Whether ``step`` is the batch solver's step, with unknowns to continue (the walk is written for it)."""
    return (tuple(step.name_in()) == WALK_INPUTS and tuple(step.name_out()) == WALK_OUTPUTS
            and step.nnz_in(2) > 0 and step.nnz_out(2) == 4)


def _newton_source(body: str, rows_in: list, rows_out: list, local: str, load: str, store: str) -> str:
    """C of the batch solver's Newton passes (mechtol.solver.batch's ``_newton``: the same tests in the same
    order, so the same bits) over whole blocks: each block of WIDTH columns takes the step, then another
    from where it got in each lane whose residual is still above the tolerance and fell by PROGRESS at
    least, up to the passes asked for; a lane that stops keeps its last step's outputs (it goes on
    computing, unread, while others step). No column leaves its block between passes."""
    nu = rows_in[2]
    keep = "".join(f"    double f{k}[{n}][{WIDTH}];\n" for k, n in enumerate(rows_out) if n)
    final = "".join(f"          for (long r = 0; r < {n}; r++) f{k}[r][j] = o{k}[r][j];\n"
                    for k, n in enumerate(rows_out) if n)
    return f"""
/* the step and Newton's further passes for n columns (n a multiple of {WIDTH}), as mechtol_step's
   arguments, then params: tol, PROGRESS, the most passes; out: each column's last step */
void mechtol_newton(long n, const long* stride, {", ".join(f"const double* restrict in{k}" for k in range(7))},
                    double* restrict out0, double* restrict out1, double* restrict out2, const double* params) {{
  const double tol = params[0], progress = params[1];
  const long passes = (long) params[2];
  for (long b = 0; b < n; b += {WIDTH}) {{
{local}{keep}    int todo[{WIDTH}];
{load}    for (long j = 0; j < {WIDTH}; j++) todo[j] = 1;
    for (long pass = 1; ; pass++) {{
      #pragma omp simd simdlen({WIDTH})
      for (long j = 0; j < {WIDTH}; j++) {{
{body}
      }}
      int more = 0;
      for (long j = 0; j < {WIDTH}; j++) {{
        if (!todo[j]) continue;
{final}        todo[j] = !(o2[1][j] <= tol) && o2[1][j] < progress * o2[0][j] && isfinite(o2[2][j]);
        if (todo[j]) {{
          more = 1;
          for (long r = 0; r < {nu}; r++) t2[r][j] = o0[r][j];
        }}
      }}
      if (!more || pass >= passes) break;
    }}
{store.replace("= o", "= f")}  }}
}}
"""


def _walk_source(body: str, rows_in: list, rows_out: list) -> str:
    """C of the continuation of failing columns (mechtol.solver.batch's ``_continue``, the same arithmetic in
    the same order: the same bits), driving the step's vector ``body`` directly.

    Each of the WIDTH lanes walks one column from the reference design to its own: every round evaluates
    the step in all lanes at once; then each lane, by itself, takes another Newton step, or ends its trial
    (the bisection's bookkeeping: its bracket, the secant prediction of the next trial), or ends its
    column's walk and takes the next column from the queue. A column stays in its lane from start to end
    (its state is the lane's), so its numbers depend on nothing else. Idle lanes hold the last inputs of
    a valid column: they compute, and are not read."""
    n_p, n_q, n_u, n_h, n_s = (max(rows_in[k], 1) for k in (0, 1, 2, 5, 6))
    n_y = max(rows_out[1], 1)
    W = WIDTH
    ins = ("X", "q", "X_ref", "U_ref", "U_lin", "scale", "sense")
    args = ", ".join(f"const double* restrict {a}" for a in ins)
    rows = {"t0": rows_in[0], "t1": rows_in[1], "t5": rows_in[5], "t6": rows_in[6]}
    # the per-column inputs the walk keeps (q, scale, sense), read when a column enters its lane
    keep = "".join(f"    for (long r = 0; r < {rows[t]}; r++) {t}[r][j] = {src}[k * stride[{i}] + r];\n"
                   for t, src, i in (("t1", "q", 1), ("t5", "scale", 5), ("t6", "sense", 6)) if rows[t])
    copy = "".join(f"        for (long r = 0; r < {n}; r++) {t}[r][j] = {t}[r][0];\n"
                   for t, n in (("t0", rows_in[0]), ("t1", rows_in[1]), ("t2", rows_in[2]), ("t3", rows_in[2]),
                                ("t4", rows_in[2]), ("t5", rows_in[5]), ("t6", rows_in[6])) if n)
    nu, npar, ny = rows_in[2], rows_in[0], rows_out[1]
    # a column entering lane j (k: its index): its inputs kept for the walk, its start at s = 0
    enter = f"""{keep}        for (long r = 0; r < {npar}; r++) dX[r][j] = X[k * stride[0] + r] - X_ref[k * stride[2] + r];
        for (long r = 0; r < {nu}; r++) {{
          tangent[r][j] = U_lin[k * stride[4] + r] - U_ref[k * stride[3] + r];
          U_ok[r][j] = U_prev[r][j] = U_ref[k * stride[3] + r];
        }}
        s_ok[j] = s_prev[j] = 0.0; s_bad[j] = 1.0; reach[j] = NAN; trials[j] = 0;
"""
    # lane j's next trial: its t, the prediction there (tangent, then secant), the design there
    trial = f"""        {{
          double so = s_ok[j], sb = s_bad[j], rc = reach[j];
          int cl = (sb - so) <= ((sb >= 1.0 && 1.0 - so < near_end) ? bracket_end : bracket);
          double tt = cl ? sb : 0.5 * (so + sb);
          if (isfinite(rc)) {{ tt = 0.5 * (so + (rc < sb ? rc : sb)); cl = 0; }}
          t[j] = tt; closed[j] = cl; pass[j] = 0;
          for (long r = 0; r < {nu}; r++) {{
            double slope = so > 0 ? (U_ok[r][j] - U_prev[r][j]) / (so - s_prev[j]) : tangent[r][j];
            double up = U_ok[r][j] + slope * (tt - so);
            t2[r][j] = up; t3[r][j] = up; t4[r][j] = U_ok[r][j];
          }}
          long c = col[j];
          for (long r = 0; r < {npar}; r++) t0[r][j] = X_ref[c * stride[2] + r] + tt * dX[r][j];
        }}
"""
    return f"""
/* the continuation of the failing columns of mechtol.solver.batch (its _continue: the same arithmetic,
   in the same order); stride[] of X, q, X_ref, U_ref, U_lin, scale, sense (0: shared); params: tol,
   PROGRESS, BRACKET, BRACKET_AT_END, NEAR_END, CONTINUATION_PASSES, MAX_TRIALS. Writes U_out and y_out
   where a column arrived (left as they are elsewhere), reached (NaN where it arrived) and ok; returns
   the number of vector rounds */
long mechtol_walk(long n, const long* stride, {args}, const double* params,
                  double* restrict U_out, double* restrict y_out, double* restrict reached,
                  signed char* restrict ok) {{
  const double tol = params[0], progress = params[1], bracket = params[2], bracket_end = params[3],
               near_end = params[4];
  const long passes = (long) params[5], max_trials = (long) params[6];
  double t0[{n_p}][{W}], t1[{n_q}][{W}], t2[{n_u}][{W}], t3[{n_u}][{W}], t4[{n_u}][{W}], t5[{n_h}][{W}],
         t6[{n_s}][{W}];
  double o0[{n_u}][{W}], o1[{n_y}][{W}], o2[4][{W}];
  double dX[{n_p}][{W}], tangent[{n_u}][{W}], U_ok[{n_u}][{W}], U_prev[{n_u}][{W}];
  double s_ok[{W}], s_prev[{W}], s_bad[{W}], reach[{W}], t[{W}];
  long col[{W}], trials[{W}], pass[{W}];
  int closed[{W}];
  long next = 0, live = 0, rounds = 0;
  if (n <= 0) return 0;
  for (long j = 0; j < {W}; j++) {{
    long k = next < n ? next++ : -1;
    col[j] = k;
    if (k < 0) continue;
    live++;
{enter}{trial}  }}
  for (long j = 0; j < {W}; j++) if (col[j] < 0) {{    /* a lane never used: lane 0's inputs, to compute on numbers */
{copy}  }}
  while (live > 0) {{
    #pragma omp simd simdlen({W})
    for (long j = 0; j < {W}; j++) {{
{body}
    }}
    rounds++;
    for (long j = 0; j < {W}; j++) {{
      if (col[j] < 0) continue;
      double res0 = o2[0][j], res1 = o2[1][j], total = o2[2][j];
      pass[j]++;
      if (!(res1 <= tol) && res1 < progress * res0 && isfinite(total) && pass[j] < passes) {{
        for (long r = 0; r < {nu}; r++) t2[r][j] = o0[r][j];      /* another Newton step */
        continue;
      }}
      int converged = res1 <= tol && isfinite(total);
      int jump = converged && o2[3][j] > 0.5, good = converged && !jump, done = 0, arrived = 0;
      if (good) {{
        s_prev[j] = s_ok[j]; s_ok[j] = t[j]; reach[j] = NAN;
        for (long r = 0; r < {nu}; r++) {{ U_prev[r][j] = U_ok[r][j]; U_ok[r][j] = o0[r][j]; }}
        if (t[j] >= 1.0) arrived = done = 1;
        else if (closed[j]) s_bad[j] = 1.0;   /* that failure came from too far: towards the design again */
      }} else if (jump) {{
        reach[j] = t[j];                      /* solvable at t, but predicted onto another branch */
      }} else {{
        if (closed[j]) done = 1;              /* failed from close by: the walk ends here */
        else s_bad[j] = t[j];
        reach[j] = NAN;
      }}
      trials[j]++;
      if (!done && trials[j] < max_trials) {{
{trial}        continue;
      }}
      long k = col[j];
      ok[k] = (signed char) arrived;
      reached[k] = arrived ? NAN : s_ok[j];
      if (arrived) {{
        for (long r = 0; r < {nu}; r++) U_out[k * {nu} + r] = o0[r][j];
        for (long r = 0; r < {ny}; r++) y_out[k * {ny} + r] = o1[r][j];
      }}
      if (next >= n) {{ col[j] = -1; live--; continue; }}   /* idle: its last inputs stay, valid numbers */
      k = col[j] = next++;
{enter}{trial}    }}
  }}
  return rounds;
}}
"""


class VectorStep:
    """A vectorised step (:func:`vector_source`) loaded from its cached library, called over the
    columns of column-major arrays in blocks of :data:`WIDTH`, split across ``threads`` (ctypes
    releases the GIL). Made by :meth:`build`."""

    def __init__(self, function, n_in: int, n_out: int, threads: int, walker=None, newton=None):
        self.function = function
        #: the continuation's driver (``_walk_source``) and Newton's passes over whole blocks
        #: (``_newton_source``), where the step is the batch solver's; else None
        self.walker, self.newton = walker, newton
        self.n_in, self.n_out = n_in, n_out
        self.threads = threads
        self._pool = concurrent.futures.ThreadPoolExecutor(threads) if threads > 1 else None

    @classmethod
    def build(cls, step: casadi.Function, threads: int) -> VectorStep | None:
        """The vectorised ``step``, or None where it cannot be had (no compiler, no libmvec, code of
        another kind, a failed build: the caller keeps its path)."""
        source = vector_source(step)
        if source is None:
            return None
        level = isa_level()
        flags = (*VECTOR_FLAGS, *((f"-march={level}",) if level else ()))
        library = cached_library(f"{step.name()}_simd", source, flags, ("-lmvec", "-lm"))
        if library is None:
            return None
        try:
            lib = ctypes.CDLL(str(library))
            fn = lib.mechtol_step
            newton, walker = (lib.mechtol_newton, lib.mechtol_walk) if _walks(step) else (None, None)
        except (OSError, AttributeError) as err:
            logger.debug("loading %s failed: %s", library, err)
            return None
        fn.restype = None
        fn.argtypes = [ctypes.c_long, ctypes.c_void_p] + [ctypes.c_void_p] * (step.n_in() + step.n_out())
        if walker is not None:
            newton.restype = None
            newton.argtypes = [*fn.argtypes, ctypes.c_void_p]
            walker.restype = ctypes.c_long
            walker.argtypes = [ctypes.c_long] + [ctypes.c_void_p] * 13
        return cls(fn, step.n_in(), step.n_out(), threads, walker, newton)

    def __call__(self, n: int, inputs: list[np.ndarray], outputs: list[np.ndarray], passes=None) -> None:
        """Evaluate n columns (a multiple of WIDTH); ``inputs`` column-major (rows x n) or shared vectors,
        ``outputs`` column-major (rows x n), written in place. ``passes``: (tol, PROGRESS, the most
        passes): Newton's passes in each block (:attr:`newton`), not one step."""
        strides = np.array([a.shape[0] if a.ndim == 2 else 0 for a in inputs], dtype=np.int64)
        extra = () if passes is None else (np.array(passes, dtype=float),)
        function = self.function if passes is None else self.newton

        def part(start, stop):
            args = [_column(a, start) for a in inputs] + [_column(a, start, every=True) for a in outputs]
            function(stop - start, strides.ctypes.data, *args, *(e.ctypes.data for e in extra))
        self._in_parts(part, n, WIDTH, THREADED)

    def walk(self, inputs: list[np.ndarray], params: np.ndarray, outputs: list[np.ndarray]) -> int:
        """The continuation of n columns by the compiled walk (``_walk_source``): ``inputs`` X, q, X_ref,
        U_ref, U_lin, scale, sense (column-major rows x n, or shared vectors), ``params`` its seven constants,
        ``outputs`` U (n_u x n), y (n_y x n), reached (n) and ok (n, int8), written in place. The columns are
        split across the threads in contiguous parts (a column's walk is its own: the split changes nothing).
        Returns the vector rounds taken."""
        n = outputs[2].shape[0]
        strides = np.array([a.shape[0] if a.ndim == 2 else 0 for a in inputs], dtype=np.int64)
        params = np.ascontiguousarray(params, dtype=float)

        def part(start, stop):
            args = [_column(a, start) for a in inputs] + [params.ctypes.data]
            args += [_column(a, start, every=True) for a in outputs]
            return self.walker(stop - start, strides.ctypes.data, *args)
        return sum(self._in_parts(part, n, 1, 2 * WIDTH * self.threads))

    def _in_parts(self, part, n: int, unit: int, least: int) -> list:
        """``part(start, stop)`` over the columns [0, n): in one call on one thread, or below ``least``
        columns; else in contiguous parts of whole ``unit`` columns, one per thread. The parts' results."""
        if self._pool is None or n < least:
            return [part(0, n)]
        cuts = [unit * round(n / unit * k / self.threads) for k in range(self.threads + 1)]
        futures = [self._pool.submit(part, a, b) for a, b in zip(cuts[:-1], cuts[1:]) if b > a]
        return [f.result() for f in futures]


def _column(a: np.ndarray, start: int, every: bool = False) -> int:
    """The address of column ``start`` of a column-major array (rows x n, or n: one number a column), or
    of a shared vector itself (1-d, not ``every``: the same for every column)."""
    if a.ndim == 2:
        return a.ctypes.data + start * a.shape[0] * a.itemsize
    return a.ctypes.data + (start * a.itemsize if every else 0)


#: numpy's histogram over uniform bins (numpy.lib._histograms_impl, numpy 1.x and 2.x: the index from
#: the value's offset, then moved by one where the edges say otherwise), one pass over the values in C
HISTOGRAM_SOURCE = b"""
void mechtol_histogram(long n, const double* restrict v, long bins, const double* restrict edges,
                       long* restrict counts) {
  const double first = edges[0], last = edges[bins], denom = last - first, scale = (double) bins;
  double f[256];
  for (long b = 0; b < n; b += 256) {
    long m = n - b < 256 ? n - b : 256;
    for (long i = 0; i < m; i++) f[i] = ((v[b + i] - first) / denom) * scale;    /* vectorised */
    for (long i = 0; i < m; i++) {
      double a = v[b + i];
      if (!(a >= first && a <= last)) continue;           /* outside the range, or NaN: not counted */
      long k = (long) f[i];
      if (k == bins) k--;
      if (a < edges[k]) k--;
      if (a >= edges[k + 1] && k != bins - 1) k++;
      counts[k]++;
    }
  }
}
"""
_HISTOGRAM: list = []


def histogram(values: np.ndarray, edges: np.ndarray) -> np.ndarray | None:
    """The counts of ``np.histogram(values, bins=len(edges) - 1, range=(edges[0], edges[-1]))`` where
    ``edges`` is ``np.linspace`` of that range (numpy's own edges: the same counts, tested), in one
    compiled pass; None without a compiler (the caller calls numpy)."""
    if not _HISTOGRAM:
        level = isa_level()
        flags = ("-O3", "-ffp-contract=off", "-fno-trapping-math", "-shared", "-fPIC",
                 *((f"-march={level}",) if level else ()))
        library = cached_library("mechtol_histogram", HISTOGRAM_SOURCE, flags, ())
        fn = None
        if library is not None:
            try:
                fn = ctypes.CDLL(str(library)).mechtol_histogram
                fn.restype = None
                fn.argtypes = [ctypes.c_long, ctypes.c_void_p, ctypes.c_long, ctypes.c_void_p, ctypes.c_void_p]
            except (OSError, AttributeError) as err:
                logger.debug("loading %s failed: %s", library, err)
                fn = None
        _HISTOGRAM.append(fn)
    fn = _HISTOGRAM[0]
    if fn is None:
        return None
    v = np.ascontiguousarray(values, dtype=float)
    e = np.ascontiguousarray(edges, dtype=float)
    counts = np.zeros(e.size - 1, dtype=np.int64)
    fn(v.size, v.ctypes.data, e.size - 1, e.ctypes.data, counts.ctypes.data)
    return counts
