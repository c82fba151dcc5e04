"""Compiled kernels, cached per user: C generated once, built by the system compiler, loaded.

:func:`load_kernel` turns a :class:`~planar_biped.nlp.kernel_form.NodeKernel` (the stance
zero dynamics at one node) into the same kernel evaluated by a shared library:
:mod:`~planar_biped.nlp.c_source` writes C for its value, Jacobian and Hessian (0.45-1.2
MB; one function each, called per node), ``$CC`` (default ``gcc``) builds it at -O0 in 1-3 s
(:func:`load_kernels`: a problem's kernels in parallel), and the library is kept in
the user's cache directory (``$PLANAR_BIPED_CACHE_DIR``, else
``$XDG_CACHE_HOME/planar_biped``, else ``~/.cache/planar_biped``) under the sha256 of the
package and CasADi versions, the compiler flags, the generator's version and the kernel's
value function itself (serialized; it determines the derivatives and their source). It holds
every number of the robot (URDF masses, lengths, leg mapping), so another robot or mapping
gets another library and an edited URDF a new one.

:func:`compiled_function` does the same for one function: the dense check's sampling functions
(the stance's ``unit`` and ``kappas``, the flight's ``node`` and ``pitch_rate``, 500-1200
instructions each, 0.1 s to build), evaluated at thousands of samples per gait 2-3 times
faster than by CasADi's virtual machine and with the same numbers bit for bit.

- Written atomically (a temporary file in the cache folder, then ``os.replace``), so parallel
  sweep workers never see a half-written library; they may both build it, harmlessly.
- Never trusted blindly: a library is used only when its sha256 matches the digest written
  beside it and its value function agrees with the uncompiled kernel at a test point;
  otherwise it is rebuilt.
- Without a working compiler the uncompiled kernel is used, with one line on stderr.
- ``PLANAR_BIPED_COMPILE=0`` skips compiling and the cache altogether (uncompiled kernels).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import shlex
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import casadi as ca
import numpy as np

from planar_biped.files import cache_dir, package_version
from planar_biped.nlp import c_source
from planar_biped.nlp.kernel_form import NodeKernel

# -O1 would evaluate CasADi's generated Hessians 3.5x faster than -O0, but takes 16 s instead of
# 2 s to build them; c_source's code at -O0 is 2-2.5x faster than CasADi's and builds in 1-3 s
# (at -O1 the stance node's Hessian builds in 22 s instead of 1.7 s and runs 17 % faster)
CFLAGS = ("-shared", "-fPIC", "-O0")
SUFFIXES = ("", "_jac", "_hess")  # the library's value, Jacobian and Hessian functions
_noticed: set[str] = set()


def compiling_enabled() -> bool:
    return os.environ.get("PLANAR_BIPED_COMPILE", "1").strip().lower() not in ("0", "no", "false")


def compiler() -> list[str]:
    """The C compiler command (``$CC``, default gcc) and the flags of a shared library."""
    return [*shlex.split(os.environ.get("CC") or "gcc"), *CFLAGS]


def source(function: ca.Function) -> str:
    """The C source of one of a kernel's functions (:mod:`planar_biped.nlp.c_source`;
    CasADi's generator for an operation it lacks)."""
    try:
        return c_source.source([function])
    except c_source.UnsupportedOperation:
        generator = ca.CodeGenerator(f"{function.name()}.c", {"with_header": False})
        generator.add(function)
        return generator.dump()


def library_path(value: ca.Function) -> Path:
    """The cached library of a kernel's value function, or of one function (see the module
    docstring for the key): the value, serialized, determines a kernel's derivatives and
    their generated source."""
    parts = [package_version(), ca.__version__, repr(CFLAGS), c_source.VERSION,
             value.serialize()]  # fmt: skip
    key = hashlib.sha256("\0".join(parts).encode()).hexdigest()
    return cache_dir() / f"{value.name()}-{key[:32]}.so"


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _write_atomically(path: Path, data: bytes) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _cpus() -> int:
    """The CPUs this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _run(command: list[str]) -> OSError | None:
    """Run the compiler; None, or its error (or its absence)."""
    try:
        done = subprocess.run(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    except OSError as exc:  # no such compiler
        return OSError(str(exc))
    if done.returncode != 0:
        lines = done.stderr.strip().splitlines()
        return OSError(lines[-1] if lines else f"exit {done.returncode}")
    return None


def _build_all(jobs: list[tuple[list[ca.Function], Path]]) -> list[OSError | None]:
    """Build each (functions, library): every function compiled to an object of its own,
    one compiler process per CPU at a time, the largest first, each started as soon as its
    source is written (on 2 CPUs walking's impact Hessian, the largest, builds on one while
    the rest build on the other); then each library's objects linked and the library
    written atomically with its digest beside it. Per job None or the compiler's error."""
    functions = sorted(((j, f) for j, (group, _) in enumerate(jobs) for f in group),
                       key=lambda jf: -jf[1].n_instructions())  # fmt: skip
    with contextlib.ExitStack() as stack:
        pool = stack.enter_context(ThreadPoolExecutor(min(_cpus(), len(functions))))
        folders = []
        for _, library in jobs:
            library.parent.mkdir(parents=True, exist_ok=True)
            folders.append(Path(stack.enter_context(
                tempfile.TemporaryDirectory(dir=library.parent, prefix=".build-"))))  # fmt: skip
        objects: list[list] = [[] for _ in jobs]
        for j, function in functions:
            c_file = folders[j] / f"{function.name()}.c"
            c_file.write_text(source(function))
            command = [*compiler(), "-c", str(c_file), "-o", str(c_file.with_suffix(".o"))]
            objects[j].append((pool.submit(_run, command), c_file.with_suffix(".o")))
        errors = []
        for (_, library), folder, built in zip(jobs, folders, objects, strict=True):
            error = next((e for e in (b.result() for b, _ in built) if e is not None), None)
            so_file = folder / "kernel.so"
            if error is None:
                error = _run([*compiler(), *(str(o) for _, o in built), "-o", str(so_file)])
            if error is None:
                os.replace(so_file, library)
                _write_atomically(library.with_suffix(".sha256"), _digest(library).encode())
            errors.append(error)
    return errors


def _intact(library: Path) -> bool:
    """The library and its digest are there, and they match."""
    digest = library.with_suffix(".sha256")
    if not (library.is_file() and digest.is_file()):
        return False
    return digest.read_text().strip() == _digest(library)


def _load(kernel: NodeKernel, library: Path) -> NodeKernel | None:
    """The kernel evaluated by ``library``, or None when it is missing, altered or wrong."""
    if not _intact(library):
        return None
    name = kernel.value.name()
    try:
        functions = [ca.external(f"{name}{suffix}", str(library)) for suffix in SUFFIXES]
    except RuntimeError:
        return None
    return kernel.with_functions(functions) if _agrees(kernel.value, functions[0]) else None


def _load_function(function: ca.Function, library: Path) -> ca.Function | None:
    """``function`` evaluated by ``library`` (under its input and output names), or None when
    the library is missing, altered or wrong."""
    if not _intact(library):
        return None
    try:
        external = ca.external(function.name(), str(library))
    except RuntimeError:
        return None
    if not _agrees(function, external):
        return None
    args = [ca.MX.sym(name, function.sparsity_in(i)) for i, name in enumerate(function.name_in())]
    return ca.Function(function.name(), args, external.call(args), function.name_in(),
                       function.name_out())  # fmt: skip


def _agrees(reference: ca.Function, compiled: ca.Function) -> bool:
    """The compiled function gives the reference's numbers at a test point."""
    rng = np.random.default_rng(0)
    args = [rng.uniform(0.1, 0.5, reference.size_in(i)) for i in range(reference.n_in())]
    expected = [np.asarray(v) for v in reference.call(args)]
    got = [np.asarray(v) for v in compiled.call(args)]
    return all(
        e.shape == g.shape and np.allclose(g, e, rtol=1e-10, atol=1e-10, equal_nan=True)
        for e, g in zip(expected, got, strict=True)
    )


def _notice(message: str) -> None:
    if message not in _noticed:
        _noticed.add(message)
        print(f"planar-biped: {message}", file=sys.stderr)


def load_kernel(kernel: NodeKernel) -> NodeKernel:
    """``kernel`` compiled (from the cache, else built into it), or itself as the fallback."""
    return load_kernels([kernel])[0]


def load_kernels(kernels: list[NodeKernel]) -> list[NodeKernel]:
    """Each kernel compiled (:func:`load_kernel`), the missing libraries built in parallel."""
    if not compiling_enabled():
        return list(kernels)
    libraries = [library_path(k.value) for k in kernels]
    loaded = _cached(kernels, libraries, _load, lambda kernel: kernel.functions)
    return [got if got is not None else k for got, k in zip(loaded, kernels, strict=True)]


def load_functions(functions: list[ca.Function]) -> list[ca.Function]:
    """Each (SX) function compiled like the kernels, or itself as the fallback: the sampling
    functions of a gait's dense check (the same numbers bit for bit, 2-3 times faster)."""
    if not compiling_enabled():
        return list(functions)
    libraries = [library_path(f) for f in functions]
    loaded = _cached(functions, libraries, _load_function, lambda function: [function])
    return [got if got is not None else f for got, f in zip(loaded, functions, strict=True)]


@functools.lru_cache(maxsize=64)
def compiled_function(function: ca.Function) -> ca.Function:
    """:func:`load_functions` of one function, once per process."""
    return load_functions([function])[0]


def _cached(items: list, libraries: list[Path], load, functions_of) -> list:
    """Each item loaded from its library (``load(item, library)``, None when missing or
    wrong); the missing ones built from ``functions_of(item)`` in parallel and loaded. None
    where there is no working compiler or a built library fails its check (one notice)."""
    loaded = [load(item, lib) for item, lib in zip(items, libraries, strict=True)]
    missing = [i for i, got in enumerate(loaded) if got is None]
    jobs = [(functions_of(items[i]), libraries[i]) for i in missing]
    errors = _build_all(jobs) if missing else []
    for i, error in zip(missing, errors, strict=True):
        if error is not None:
            _notice(f"no working C compiler ({compiler()[0]}: {error}); using uncompiled kernels")
            continue
        loaded[i] = load(items[i], libraries[i])
        if loaded[i] is None:
            _notice(f"compiled kernel {libraries[i]} failed its check; using uncompiled kernels")
    return loaded
