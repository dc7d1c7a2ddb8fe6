"""Foreign work that can run away (parsing a hostile mesh or asset) in a child process with a
time and memory budget.

A parser working on a huge or hostile file can take minutes, or all the memory, inside one
long call that no signal interrupts (a C loop in NumPy, Mitsuba or a regex holds the
interpreter: a Python signal handler runs only once it returns). :func:`call` runs
``module.function(*args)`` in a fresh interpreter instead:

* its address space is limited (``RLIMIT_AS``, ``memory`` bytes, at most what this process
  may have), so a file that asks for too much memory is one :class:`BudgetError`, not a
  machine swapping;
* it is killed when ``seconds`` are spent (:class:`BudgetError`);
* it dies with this process (``PR_SET_PDEATHSIG``): a Ctrl-C or SIGTERM here is acted on at
  once (this process only waits on a pipe, which a signal interrupts), and the child goes too;
* what the function returns, or the exception it raises, comes back pickled and is returned
  or raised here; a child that crashes (SIGSEGV) or runs out of memory is a BudgetError.

``standalone=True`` loads the module from its file alone (without its package, so without
pydantic: NumPy is all it imports), for a module with no package-relative imports
(``meshcheck``); its results must then be built-in types (the child's classes are not this
process's). Otherwise the module is imported by name, with the caller's ``--allow-large``
and ``--allow-outside`` (``allow``) in force there too.
"""

from __future__ import annotations

import math
import os
import pickle
import subprocess
import sys

from .errors import SceneError


def env_seconds(name: str, default: float) -> float:
    """The seconds the environment variable ``name`` gives (a budget, e.g.
    ``LIGHTCHECK_MESH_BUDGET_S``, read where a budget is used, not at import), ``default`` where it is unset or empty; anything but a finite
    number in (0, 1e6] is one :class:`SceneError` line."""
    given = os.environ.get(name, "").strip()
    if not given:
        return default
    try:
        value = float(given)
    except ValueError:
        value = math.nan
    if not 0 < value <= 1e6:  # NaN too
        raise SceneError(f"{name}={given[:40]!r}: must be a number of seconds in (0, 1e6] (docs/limits.md)")
    return value


class BudgetError(ValueError):
    """The child ran out of time or memory, or crashed: ``str(err)`` says which (one line);
    ``kind`` is ``"time"``, ``"memory"`` or ``"failed"``, and ``reason`` the short cause of a
    failed child (``"it crashed, SIGSEGV"``, its last line of stderr), for a caller's own line."""

    def __init__(self, message: str, kind: str, reason: str = ""):
        super().__init__(message)
        self.kind, self.reason = kind, reason


_CHILD = r"""
import ctypes, os, pickle, resource, signal, sys
parent = int(sys.argv[1])
try:  # die with the parent: a Ctrl-C there must not leave the parser running here
    ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)
except Exception:
    pass
if os.getppid() != parent:
    sys.exit(3)
limit = int(sys.argv[2])
soft, hard = resource.getrlimit(resource.RLIMIT_AS)
if soft != resource.RLIM_INFINITY:  # never more than the user allows lightcheck itself
    limit = min(limit, soft)
resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
job = pickle.loads(sys.stdin.buffer.read())
try:
    if job["standalone"]:
        import importlib.util
        spec = importlib.util.spec_from_file_location("_lightcheck_child_" + job["name"], job["file"])
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module  # dataclasses look their module up
        spec.loader.exec_module(module)
    else:
        import importlib
        module = importlib.import_module(job["module"])
        from lightcheck.scenes import limits
        limits.allowing(job["large"]).__enter__()
        limits.allowing_outside(job["outside"]).__enter__()
    result = ("ok", getattr(module, job["function"])(*job["args"]))
except MemoryError:
    result = ("memory", None)
except BaseException as exc:
    try:
        pickle.dumps(exc)
        result = ("raise", exc)
    except Exception:
        result = ("raise", ValueError(f"{type(exc).__name__}: {str(exc)[:200]}"))
try:
    data = pickle.dumps(result)
except MemoryError:
    data = pickle.dumps(("memory", None))
sys.stdout.buffer.write(data)
sys.stdout.flush()
os._exit(0)
"""


def call(
    module,
    function: str,
    args: tuple,
    *,
    seconds: float,
    memory: int,
    what: str,
    standalone: bool = False,
    allow=(False, False),
):
    """``module.function(*args)`` in a child process with a budget (see the module's text).

    ``module`` is the module object itself; ``what`` names the work in an error
    (``"checking it"``); ``allow``: ``--allow-large`` and ``--allow-outside`` as in force
    here (``scenes.limits``), set in the child. Raises what the function raised, or :class:`BudgetError`.
    """
    job = {
        "standalone": standalone,
        "module": module.__name__,
        "name": module.__name__.rsplit(".", 1)[-1],
        "file": module.__file__,
        "function": function,
        "args": args,
        "large": allow[0],
        "outside": allow[1],
    }
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")  # no thread pools' buffers
    proc = subprocess.Popen(
        [sys.executable, "-c", _CHILD, str(os.getpid()), str(int(memory))],
        env=env,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    try:
        out, err = proc.communicate(pickle.dumps(job), timeout=seconds)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        raise BudgetError(f"{what} took more than {seconds:g} s (stopped; docs/limits.md)", "time") from None
    except BaseException:
        proc.kill()
        raise
    try:
        kind, value = pickle.loads(out)
    except Exception:
        import signal

        text = err.decode("utf-8", "replace")
        if proc.returncode < 0:
            reason = f"it crashed, {signal.Signals(-proc.returncode).name}"
        elif "MemoryError" in text or "bad_alloc" in text or "Cannot allocate" in text:
            reason = f"it needed more than {memory / 2**30:.3g} GB of memory"
        else:
            reason = next((line for line in reversed(text.splitlines()) if line.strip()), "no output")[:120]
        raise BudgetError(f"{what} failed ({reason}; docs/limits.md)", "failed", reason) from None
    if kind == "ok":
        return value
    if kind == "memory":
        raise BudgetError(
            f"{what} needed more than {memory / 2**30:.3g} GB of memory (stopped; docs/limits.md)",
            "memory",
        )
    raise value
