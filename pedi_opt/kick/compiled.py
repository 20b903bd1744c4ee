"""Compiled multibody samples: C code of the per-sample function and its derivatives, compiled
once per robot into a user cache and loaded with ``casadi.external`` afterwards.

The whole-kick NLP calls one SX function at every constraint sample (the robot's joint torques,
support wrench rows, toe and foot points at a sample's joint positions, speeds, accelerations and
support wrench) together with its Jacobian and its multiplier-weighted Hessian
(:class:`~pedi_opt.kick.nlp.SampledDerivatives`). CasADi's virtual machine evaluates them about
8x slower than the same expressions compiled by ``gcc -O1`` (GR-001: 2.4 ms against 0.28 ms a
sample Hessian; the results are bit-identical), and they are the largest part of an IPOPT
iteration. They depend on the robot and the constraint set only, not on the goal, the mesh or the
problem's numbers, so one compiled library serves every solve of that robot.

Modes (``solver.compile`` of a problem; env ``PEDI_OPT_COMPILE`` replaces the default ``auto``):

* ``auto``: use the library if it is in the cache; if not, solve with CasADi's VM and start
  ``gcc`` in the background (a detached process: about 1-2 min for GR-001, more for Talos) so
  that the next solve of the robot finds it;
* ``wait``: compile now if it is not in the cache, then use it;
* ``never``: CasADi's VM only.

The cache is ``$PEDI_OPT_CACHE_DIR``, else ``$XDG_CACHE_HOME/pedi_opt``, else
``~/.cache/pedi_opt``. A library is named by a hash of the serialized sample function, the
CasADi version, the compiler's version and flags and the machine's architecture; a library that
cannot be built or loaded is skipped (the VM is used) and the reason kept in
:attr:`SampleLibrary.status`. A background compilation that failed leaves a ``.failed`` marker
and is not started again in the background; ``wait`` tries again.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import platform
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca

COMPILE_MODES = ("auto", "wait", "never")
"""The values of ``solver.compile`` and ``PEDI_OPT_COMPILE``."""
CFLAGS = ("-O1", "-fPIC", "-shared")
"""gcc flags of a library (``-O1``: ``-O2`` compiles 5x longer for no faster code)."""
FUNCTIONS = ("sample", "sample_jac", "sample_hess")
"""The functions of a library: the sample's value, its Jacobian nonzeros and its weighted Hessian's
upper-triangle nonzeros (:meth:`~pedi_opt.kick.nlp.SampledDerivatives._sample_functions`)."""
LOCK_STALE_S = 3600.0
"""A background compilation older than this [s] is taken as dead and may be started again."""


def cache_dir() -> Path:
    """Where compiled libraries are kept (created on first use)."""
    env = os.environ.get("PEDI_OPT_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME")
    return (Path(base) if base else Path.home() / ".cache") / "pedi_opt"


def compile_mode(requested: str = "auto") -> str:
    """The mode in force: ``requested``, except that ``auto`` yields to ``PEDI_OPT_COMPILE``."""
    if requested not in COMPILE_MODES:
        raise ValueError(f"compile mode {requested!r}: expected one of {', '.join(COMPILE_MODES)}")
    env = os.environ.get("PEDI_OPT_COMPILE", "").strip().lower()
    return env if requested == "auto" and env in COMPILE_MODES else requested


@functools.lru_cache(maxsize=1)
def compiler() -> str | None:
    """``gcc``'s path and version (``"/usr/bin/gcc 12.2.0"``), or None without one."""
    path = shutil.which(os.environ.get("CC", "gcc")) or shutil.which("cc")
    if not path:
        return None
    try:
        out = subprocess.run([path, "-dumpfullversion", "-dumpversion"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None
    return f"{path} {out.stdout.strip()}" if out.returncode == 0 else None


def sample_key(fn: ca.Function) -> str:
    """The library name of a sample function: a hash of its serialization, CasADi's version,
    the compiler, :data:`CFLAGS` and the machine's architecture (20 hex digits)."""
    h = hashlib.sha256()
    for part in (fn.serialize(), ca.__version__, compiler() or "", " ".join(CFLAGS), platform.machine(),
                 platform.system()):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()[:20]


@dataclass
class SampleLibrary:
    """The compiled sample functions of one key, or why there are none.

    Attributes:
        key: :func:`sample_key` of the sample function.
        status: ``loaded`` (from the cache), ``compiled`` (now, mode ``wait``), ``compiling``
            (in the background: this solve uses the VM), ``vm`` (mode ``never``) or
            ``unavailable: REASON``.
        functions: ``sample``, ``sample_jac``, ``sample_hess`` as ``casadi.external``, when
            ``loaded`` or ``compiled``.
        meta: What the derivation knew besides the functions (sizes, sparsity patterns).
        compile_time_s: gcc's time when compiled now [s].
    """

    key: str
    status: str
    functions: dict = field(default_factory=dict)
    meta: dict = field(default_factory=dict)
    compile_time_s: float = 0.0

    @property
    def usable(self) -> bool:
        """Whether the compiled functions are there to use."""
        return bool(self.functions)


def _paths(key: str) -> dict:
    d = cache_dir()
    return {"dir": d, "so": d / f"samples-{key}.so", "meta": d / f"samples-{key}.json",
            "lock": d / f"samples-{key}.lock", "log": d / f"samples-{key}.log",
            "failed": d / f"samples-{key}.failed"}


def function_names(key: str) -> dict:
    """The C symbol of each of :data:`FUNCTIONS` in the library of ``key`` (unique per key, so that
    libraries of several robots can be loaded in one process)."""
    return {name: f"pedi_{key}_{name}" for name in FUNCTIONS}


def load(key: str) -> SampleLibrary | None:
    """The library of ``key`` from the cache, or None if it is not there (or does not load)."""
    p = _paths(key)
    if not (p["so"].exists() and p["meta"].exists()):
        return None
    try:
        meta = json.loads(p["meta"].read_text())
        fns = {name: ca.external(sym, str(p["so"])) for name, sym in function_names(key).items()}
    except (OSError, ValueError, RuntimeError):
        return None
    return SampleLibrary(key, "loaded", fns, meta)


def _write_sources(key: str, functions: dict, meta: dict, where: Path) -> Path:
    """C code of ``functions`` (renamed to :func:`function_names`) in ``where``; returns the .c path."""
    names = function_names(key)
    cg = ca.CodeGenerator(f"samples_{key}.c")  # a bare file name; generate() puts it under a prefix
    for name in FUNCTIONS:
        f = functions[name]
        cg.add(ca.Function(names[name], f.sx_in(), f.call(f.sx_in()), f.name_in(), f.name_out()))
    cg.generate(str(where) + os.sep)
    (where / f"samples-{key}.json").write_text(json.dumps(meta))
    return where / f"samples_{key}.c"


def _gcc_command(source: Path, target: Path) -> list[str]:
    return [compiler().split(" ")[0], *CFLAGS, str(source), "-o", str(target), "-lm"]


def compile_now(key: str, functions: dict, meta: dict, notify: bool = False) -> SampleLibrary:
    """Compile ``functions`` into the cache (blocking) and load them; ``notify``: say so on stderr."""
    if compiler() is None:
        return SampleLibrary(key, "unavailable: no C compiler (gcc) found")
    p = _paths(key)
    p["dir"].mkdir(parents=True, exist_ok=True)
    if notify:
        print(f"pedi_opt: compiling this robot's multibody sample derivatives (once; about 1-3 min) into {p['so']}",
              file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(dir=p["dir"]) as tmp:
        src = _write_sources(key, functions, meta, Path(tmp))
        so = Path(tmp) / p["so"].name
        out = subprocess.run(_gcc_command(src, so), capture_output=True, text=True)
        if out.returncode != 0:
            p["log"].write_text(out.stdout + out.stderr)
            return SampleLibrary(key, f"unavailable: gcc failed (its output: {p['log']})")
        p["failed"].unlink(missing_ok=True)
        os.replace(Path(tmp) / p["meta"].name, p["meta"])
        os.replace(so, p["so"])  # the library last: its presence means the pair is complete
    lib = load(key)
    if lib is None:
        return SampleLibrary(key, "unavailable: the compiled library does not load")
    lib.status, lib.compile_time_s = "compiled", time.perf_counter() - t0
    return lib


def _lock_is_fresh(lock: Path) -> bool:
    try:
        return time.time() - lock.stat().st_mtime < LOCK_STALE_S
    except OSError:
        return False


def compile_in_background(key: str, functions: dict, meta: dict, notify: bool = False) -> SampleLibrary:
    """Write the C code now and leave ``gcc`` running in a detached process that moves the
    library into the cache when done (one per key at a time: a lock file marks it)."""
    if compiler() is None:
        return SampleLibrary(key, "unavailable: no C compiler (gcc) found")
    p = _paths(key)
    p["dir"].mkdir(parents=True, exist_ok=True)
    if p["failed"].exists():  # not again in the background: `wait` retries, and says why
        return SampleLibrary(key, f"unavailable: its compilation failed (gcc's output: {p['log']})")
    if _lock_is_fresh(p["lock"]):
        return SampleLibrary(key, "compiling")
    try:
        fd = os.open(p["lock"], os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        os.close(fd)
    except FileExistsError:  # stale: take it over
        p["lock"].touch()
    tmp = Path(tempfile.mkdtemp(prefix=f"build-{key}-", dir=p["dir"]))
    src = _write_sources(key, functions, meta, tmp)
    so_tmp = tmp / p["so"].name
    q = shlex.quote
    gcc = " ".join(q(a) for a in _gcc_command(src, so_tmp))
    script = (f"if {gcc}; then mv {q(str(tmp / p['meta'].name))} {q(str(p['meta']))} && "
              f"mv {q(str(so_tmp))} {q(str(p['so']))}; else touch {q(str(p['failed']))}; fi; "
              f"rm -rf {q(str(tmp))} {q(str(p['lock']))}")
    with open(p["log"], "w") as log:
        subprocess.Popen(["sh", "-c", script], stdout=log, stderr=log, stdin=subprocess.DEVNULL,
                         start_new_session=True)
    if notify:
        print(f"pedi_opt: compiling this robot's multibody sample derivatives in the background (once; "
              f"about 1-3 min) into {p['so']}; this solve uses CasADi's VM, later ones the compiled code "
              f"(PEDI_OPT_COMPILE=never switches this off)", file=sys.stderr)
    return SampleLibrary(key, "compiling")
