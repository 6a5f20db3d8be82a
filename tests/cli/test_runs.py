"""Interrupted and concurrent runs, and determinism across processes (real subprocesses)."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

MECHTOL = [sys.executable, "-m", "mechtol"]


def _interruptible():
    """For a child that a test interrupts: SIGINT back to its default disposition before Python starts
    (a job started in the background of a non-interactive shell inherits SIGINT ignored, which Python,
    like any Unix program, keeps), so that the child's Python installs its KeyboardInterrupt handler."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.fixture
def interrupt_handler():
    """Python's own SIGINT handler in this process for the test (the suite may run in the background
    with SIGINT ignored, where an os.kill(SIGINT) would do nothing), the disposition restored after."""
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


def test_two_runs_into_one_results_folder(tmp_path):
    out = tmp_path / "results"
    runs = [subprocess.Popen([*MECHTOL, "reproduce", *targets, "--out", str(out), "--quiet"])
            for targets in (["appendix-a", "table3.3"], ["fig3.1", "table5.1"])]
    assert [r.wait(timeout=300) for r in runs] == [0, 0]
    for target in ("appendix-a", "table3.3", "fig3.1", "table5.1"):
        json.loads((out / target / "summary.json").read_text())       # complete
        assert (out / target / "README.md").stat().st_size > 0
    assert not list(out.rglob("*.tmp"))


def test_an_interrupted_run_leaves_complete_files_or_none(tmp_path):
    # `reproduce all` writes its targets one after another over about a minute: interrupted as soon as
    # the first summary appears, it has most of them still to do, so the run is cut short for certain
    from mechtol.reproduce import TARGETS

    out = tmp_path / "results"

    def summaries():             # moved in: pathlib's "*" matches the hidden staging folders as well
        return [p for p in out.glob("*/summary.json") if not p.parent.name.startswith(".")]

    run = subprocess.Popen([*MECHTOL, "reproduce", "all", "--out", str(out), "--quiet"], stderr=subprocess.PIPE,
                           preexec_fn=_interruptible)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not summaries():
        time.sleep(0.05)
    assert run.poll() is None, "the run ended before it could be interrupted"
    run.send_signal(signal.SIGINT)
    _, err = run.communicate(timeout=120)
    assert run.returncode == 130                       # 128 + SIGINT: it stopped because it was told to
    assert b"interrupted" in err and b"Traceback" not in err
    written = summaries()
    assert 1 <= len(written) < len(TARGETS)            # cut short, and what it wrote is kept
    for summary in written:
        json.loads(summary.read_text())                # every summary present is complete
    assert not list(out.rglob("*.tmp")) and not list(out.rglob(".*.tmp"))


@pytest.mark.parametrize("problem", ["fourbar_fig41.toml", "force_gauge.toml"])
def test_the_same_seed_gives_identical_summaries_across_processes(problems, problem):
    def mc():
        out = subprocess.run([*MECHTOL, "analyze", str(problems / problem), "--method", "mc", "--samples", "30000",
                              "--seed", "17", "--json"], capture_output=True, text=True, check=True).stdout
        return json.loads(out)["mc"]
    assert json.dumps(mc(), sort_keys=True) == json.dumps(mc(), sort_keys=True)


def test_a_ctrl_c_inside_ipopt_stays_an_interrupt(interrupt_handler):
    # CasADi's IPOPT interface catches a KeyboardInterrupt raised in its callbacks and returns the
    # status NonIpopt_Exception_Thrown; mechtol's worst case, FORM, allocation and design would then
    # try their next start and carry on (a reproduce run once ignored Ctrl-C this way). Here the
    # objective sends the SIGINT itself, on its fifth evaluation: deterministic, in the main thread.
    import os

    import casadi

    from mechtol import solver_options

    class Objective(casadi.Callback):
        def __init__(self):
            casadi.Callback.__init__(self)
            self.calls = 0
            self.construct("objective", {"enable_fd": True})

        def eval(self, arg):
            self.calls += 1
            if self.calls == 5:
                os.kill(os.getpid(), signal.SIGINT)
            return [(arg[0] - 3) ** 2]

    f = Objective()
    x = casadi.MX.sym("x")
    solver = casadi.nlpsol("s", "ipopt", {"x": x, "f": f(x)}, solver_options.IPOPT_SILENT)
    with pytest.raises(KeyboardInterrupt):
        solver_options.ipopt(solver, x0=0.0)
    assert f.calls >= 5
    # what IPOPT itself makes of it, which the wrapper turns back into the interrupt
    f.calls = 0
    solver(x0=0.0)
    assert solver.stats()["return_status"] == "NonIpopt_Exception_Thrown"
    # and without an interrupt the wrapper gives the solution and its status
    f.calls = 10
    solution, status = solver_options.ipopt(solver, x0=0.0)
    assert status == "Solve_Succeeded" and float(solution["x"]) == pytest.approx(3.0)


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")    # the swallowing, shown
def test_an_interrupt_a_weakref_callback_swallowed_is_raised_again(interrupt_handler):
    # a Ctrl-C handled while a weakref callback runs (matplotlib's transforms have them) is printed as
    # "Exception ignored" and lost; a reproduce run once went on to the end that way. Within
    # interrupts_kept the noted interrupt is raised at the next checkpoint, or when the block ends
    import os
    import weakref

    from mechtol.errors import checkpoint, interrupts_kept

    class Thing:
        pass

    def callback(_):
        os.kill(os.getpid(), signal.SIGINT)
        for _ in range(10_000):          # the handler runs here, inside the callback
            pass

    def swallow():
        thing = Thing()
        ref = weakref.ref(thing, callback)
        del thing                        # the callback runs; its KeyboardInterrupt is discarded
        return ref

    reached = []
    with pytest.raises(KeyboardInterrupt):
        with interrupts_kept():
            swallow()
            reached.append("after the callback")      # the interrupt did not stop this line
            checkpoint()
            reached.append("after the checkpoint")
    assert reached == ["after the callback"]
    with pytest.raises(KeyboardInterrupt):             # no checkpoint: the block's end raises it
        with interrupts_kept():
            swallow()
    with interrupts_kept():                            # and nothing is left over for the next block
        checkpoint()
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_a_swallowed_interrupt_stays_noted_until_the_outermost_block_ends(interrupt_handler):
    # a SIGINT was sometimes lost (issue 42's stop, 4 in 80 runs): the checkpoint that raised a noted
    # interrupt, and every inner block it left, forgot it, so an interrupt swallowed a second time (by a
    # C function clearing the error, or an inner caller) was gone. Now every checkpoint raises it again
    # until the outermost block ends, and it wins over the error it caused on its way out
    import os

    from mechtol.errors import checkpoint, interrupts_kept

    def swallowed(action):
        try:
            action()
        except KeyboardInterrupt:
            return True
        return False

    def sigint():
        os.kill(os.getpid(), signal.SIGINT)
        for _ in range(10_000):          # the handler runs here
            pass

    def inner():
        with interrupts_kept():
            assert swallowed(sigint)                         # swallowed where it was raised
        raise AssertionError("the inner block ended without raising the noted interrupt")

    with pytest.raises(KeyboardInterrupt) as leaving:
        with interrupts_kept():
            assert swallowed(inner)                          # its end raised it; an inner caller swallows it
            assert swallowed(checkpoint)                     # raised again, swallowed again ...
            assert swallowed(checkpoint)                     # ... and again
            raise ValueError("the failed solve the interrupt caused")
    assert isinstance(leaving.value.__cause__, ValueError)
    with interrupts_kept():                                  # forgotten once the outermost block has ended
        checkpoint()
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_an_interrupt_another_thread_took_before_reproduces_exec_reaches_the_new_process(interrupt_handler,
                                                                                            monkeypatch):
    # `reproduce` blocks SIGINT in its thread and execs itself pinned; numpy's OpenBLAS workers do not
    # block it, so a Ctrl-C just before the exec was taken by one of them and the exec erased it (the
    # run went on for minutes). The C handler writes it into the wakeup pipe the new process inherits
    import importlib
    import os
    import select
    import threading

    from mechtol import cli

    environment = importlib.import_module("mechtol.reproduce.environment")   # the module, not its function

    class Execed(Exception):
        pass

    taken, seen = [], {}
    done = threading.Event()
    worker = threading.Thread(target=done.wait, args=(30,))      # started before the block, as OpenBLAS's are
    worker.start()

    def execve(path, args, env):
        signal.pthread_kill(worker.ident, signal.SIGINT)        # the C handler runs in the worker
        pipe = int(env[cli.INTERRUPT_PIPE])
        if select.select([pipe], [], [], 10)[0]:
            seen["byte"] = os.read(pipe, 64)
        raise Execed

    monkeypatch.setattr(environment, "reference_platform", lambda environ=None: {"MECHTOL_ISA": "x86-64-v3"})
    monkeypatch.setattr(os, "execve", execve)
    signal.signal(signal.SIGINT, lambda signum, frame: taken.append(signum))   # this process's own, no raise
    try:
        with pytest.raises(Execed):
            cli._as_the_reference(["reproduce", "all"])
    finally:
        done.set()
        worker.join()
    assert seen.get("byte") == bytes([signal.SIGINT])
    assert signal.set_wakeup_fd(-1) == -1                     # the wakeup restored
    assert signal.SIGINT not in signal.pthread_sigmask(signal.SIG_BLOCK, set())     # unblocked again


def test_the_new_process_raises_the_interrupt_the_pipe_holds():
    import os

    from mechtol.cli import INTERRUPT_PIPE

    def run(byte):
        read, write = os.pipe()
        os.write(write, byte)
        os.close(write)
        try:
            return subprocess.run([*MECHTOL, "--version"], env={**os.environ, INTERRUPT_PIPE: str(read)},
                                  pass_fds=(read,), capture_output=True, text=True, preexec_fn=_interruptible)
        finally:
            os.close(read)

    interrupted = run(bytes([signal.SIGINT]))
    assert interrupted.returncode == 130 and interrupted.stderr.splitlines() == ["mechtol: interrupted"]
    calm = run(b"")
    assert calm.returncode == 0 and calm.stdout.startswith("mechtol ") and calm.stderr == ""
    odd = subprocess.run([*MECHTOL, "--version"], env={**os.environ, INTERRUPT_PIPE: "not a pipe"},
                         capture_output=True, text=True)
    assert odd.returncode == 0


def test_reproduce_computes_as_the_reference_platform(tmp_path):
    # results/ were written on x86-64-v3 (numpy's X86_V3 loops, OpenBLAS Haswell, the step at v3):
    # the command pins itself to that platform where the CPU can run it, so that a newer CPU
    # (AVX-512 here) writes the same bytes; MECHTOL_REPRODUCE_PLATFORM=native uses its own kernels
    import os

    from mechtol.reproduce.environment import PLATFORM_VARIABLE, REFERENCE, _PINS, environment, reference_platform

    env = {k: v for k, v in os.environ.items() if k not in (*_PINS, PLATFORM_VARIABLE)}
    if reference_platform(env) is None:
        pytest.skip("not Linux on an x86-64 with AVX2 and FMA: there is nothing to pin")
    for setting, out in ((None, tmp_path / "pinned"), ("native", tmp_path / "native")):
        run_env = {**env, **({PLATFORM_VARIABLE: setting} if setting else {})}
        subprocess.run([*MECHTOL, "reproduce", "appendix-a", "--out", str(out), "--quiet"], env=run_env,
                       check=True, timeout=300)
        recorded = json.loads((out / "environment.json").read_text())
        if setting is None:
            assert recorded["numpy_cpu_features"] == ["X86_V3"]
            assert recorded["blas"]["numpy"]["kernel"] == "Haswell"
            assert recorded["batch_step"]["isa"] in (REFERENCE, None)       # None: no C compiler
        elif not os.environ.get("NPY_DISABLE_CPU_FEATURES"):                # this process unpinned
            assert recorded["numpy_cpu_features"] == environment()["numpy_cpu_features"]


def test_an_inherited_ignored_interrupt_is_kept():
    # a run started with SIGINT ignored (nohup, a background job of a script) keeps it ignored, as Unix
    # programs do: mechtol's interrupt bookkeeping installs its handler only over Python's own
    code = ("import signal, sys\n"
            "from mechtol.errors import interrupts_kept\n"
            "assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN\n"
            "with interrupts_kept():\n"
            "    inside = signal.getsignal(signal.SIGINT)\n"
            "sys.exit(0 if inside is signal.SIG_IGN and signal.getsignal(signal.SIGINT) is signal.SIG_IGN else 1)\n")
    ignored = subprocess.run([sys.executable, "-c", code], preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    assert ignored.returncode == 0
    # and a SIGINT such a run receives does not stop it, nor is it noted for a later checkpoint
    code = ("import os, signal\n"
            "from mechtol.errors import checkpoint, interrupts_kept\n"
            "with interrupts_kept():\n"
            "    os.kill(os.getpid(), signal.SIGINT)\n"
            "    sum(range(100_000))\n"
            "    checkpoint()\n"
            "print('kept going')\n")
    run = subprocess.run([sys.executable, "-c", code], preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN),
                         capture_output=True, text=True)
    assert run.returncode == 0 and run.stdout == "kept going\n", run.stderr


@pytest.mark.parametrize("delay", [0.3, 0.7, 1.5])
@pytest.mark.parametrize("command", [
    ["analyze", "{problems}/fourbar_fig41.toml", "--samples", "100000000", "--yes"],
    ["report", "{problems}/fourbar_fig41.toml", "--out", "{tmp}/report", "--format", "html", "--samples", "5000000"],
    ["sweep", "{problems}/jansen.toml", "--samples", "200000", "--yes"],
    ["reproduce", "all", "--out", "{tmp}/results"],
], ids=["analyze", "report", "sweep", "reproduce"])
def test_an_interrupt_at_any_instant_ends_in_one_line(problems, tmp_path, command, delay):
    # issue 38: a Ctrl-C in the first second (the imports, a compile, reproduce's restart pinned to the
    # reference platform) printed a Python traceback. SIGINT to the process alone, at several instants:
    # status 130 and the one line, nothing else (cache of its own: a first compile is among the instants)
    argv = [a.format(problems=problems, tmp=tmp_path) for a in command]
    env = {**os.environ, "MECHTOL_CACHE_DIR": str(tmp_path / "cache")}
    run = subprocess.Popen([*MECHTOL, *argv, "--quiet"], stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, env=env,
                           preexec_fn=_interruptible)
    time.sleep(delay)
    assert run.poll() is None, "the command ended before it could be interrupted"
    run.send_signal(signal.SIGINT)
    try:
        _, err = run.communicate(timeout=60)
    except subprocess.TimeoutExpired:           # the interrupt was lost: end the run, and fail
        run.kill()
        run.communicate()
        raise AssertionError("the interrupt was lost: the command ran on for 60 s") from None
    assert run.returncode == 130, err
    assert err.decode().splitlines() == ["mechtol: interrupted"], err
    assert not list((tmp_path / "cache").glob("**/*.tmp"))


def test_a_pin_already_in_the_environment_does_not_stop_the_others(tmp_path):
    # issue 38, item 5: a machine whose environment sets OPENBLAS_CORETYPE=Haswell (the pin's own
    # value) made reference_platform give up altogether, so reproduce ran numpy's AVX-512 loops and
    # the step at x86-64-v4 and rewrote results/ in their last digits. A variable set to another value
    # is still the user's choice.
    import os

    from mechtol.reproduce.environment import PLATFORM_VARIABLE, _PINS, reference_platform

    env = {k: v for k, v in os.environ.items() if k not in (*_PINS, PLATFORM_VARIABLE)}
    pins = reference_platform(env)
    if pins is None:
        pytest.skip("not Linux on an x86-64 with AVX2 and FMA: there is nothing to pin")
    assert reference_platform({**env, "OPENBLAS_CORETYPE": "Haswell"}) == pins
    assert reference_platform({**env, "OPENBLAS_CORETYPE": "SkylakeX"}) is None
    out = tmp_path / "pinned"
    subprocess.run([*MECHTOL, "reproduce", "appendix-a", "--out", str(out), "--quiet"],
                   env={**env, "OPENBLAS_CORETYPE": "Haswell"}, check=True, timeout=300)
    assert json.loads((out / "environment.json").read_text())["numpy_cpu_features"] == ["X86_V3"]
