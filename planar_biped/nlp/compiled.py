"""Compiled kernels, cached per user: C generated once, built by the system compiler, loaded.

:func:`load_kernels` turns :class:`~planar_biped.nlp.kernel_form.NodeKernel` objects (the
stance zero dynamics at one node, ...) into the same kernels evaluated by shared libraries:
:mod:`~planar_biped.nlp.c_source` writes C for each one's value, Jacobian and Hessian (0.45-1.2
MB; one function each, called per node), ``$CC`` (default ``gcc``) builds it at -O0, and the
library is kept in the user's cache (:mod:`~planar_biped.nlp.cache`: ``$PLANAR_BIPED_CACHE_DIR``,
else ``$XDG_CACHE_HOME/planar_biped``, else ``~/.cache/planar_biped``) under the sha256 of the
package and CasADi versions, the compiler flags, the generator's version and the kernel's value
function itself (serialized; it determines the derivatives and their source). It holds every
number of the robot (URDF masses, lengths, leg mapping), so another robot or mapping gets
another library and an edited URDF a new one.

A missing library is built in the background (:class:`~planar_biped.nlp.cache.Build`): the
kernels are returned uncompiled at once, the same numbers bit for bit, and
:class:`~planar_biped.nlp.program.NLP` switches to the compiled ones at its next solve once
:func:`generation` says they are there. A process that ends normally while a build runs
leaves it to finish (one line says so), so the next run finds the cache filled; Ctrl-C or
SIGTERM ends it. On an empty cache ``optimize walking --speed 2`` so takes about as long as
with uncompiled kernels, instead of the compile's time and then the solve.

:func:`compiled_function` does the same for one function: the dense check's sampling functions
(the stance's ``unit`` and ``kappas``, the flight's ``node`` and ``pitch_rate``), evaluated at
thousands of samples per gait 2-3 times faster than by CasADi's virtual machine.

- Never trusted blindly: a library is loaded only when its content has the sha256 its file name
  states, and used only when its value function agrees with the uncompiled one at a test point.
- Whatever fails (no compiler, a compiler that hangs or writes nothing, an unusable cache
  folder, a full disk), the uncompiled kernels are used, with one line on stderr.
- ``PLANAR_BIPED_COMPILE=0`` skips compiling and the cache altogether (uncompiled kernels);
  ``PLANAR_BIPED_COMPILE=wait`` builds a missing library before returning (no background).
"""

from __future__ import annotations

import atexit
import hashlib
import os
import sys

import casadi as ca
import numpy as np

from planar_biped.files import package_version
from planar_biped.nlp import c_source, cache
from planar_biped.nlp.kernel_form import NodeKernel
from planar_biped.progress import Meter, clock

SUFFIXES = ("", "_jac", "_hess")  # the library's value, Jacobian and Hessian functions
RATE = 12000.0  # C operations (SX instructions) gcc -O0 builds per second and CPU, about
NICE = 10  # a background build's lower priority: the solves keep their CPUs
_noticed: set[str] = set()
_builds: list[cache.Build] = []
_pending: set[str] = set()  # stems being built, here or by another process
_given_up: set[str] = set()  # stems not to build again in this process (a build failed)
_state = {"generation": 0, "waiting": False}
_functions: dict[ca.Function, ca.Function] = {}  # compiled_function's results


def mode() -> str:
    """``off`` (``PLANAR_BIPED_COMPILE=0``), ``wait`` or ``background`` (the default)."""
    value = os.environ.get("PLANAR_BIPED_COMPILE", "1").strip().lower()
    return "off" if value in ("0", "no", "false") else "wait" if value == "wait" else "background"


def compiling_enabled() -> bool:
    return mode() != "off"


def library_stem(value: ca.Function) -> str:
    """The cached library's name before its content digest (see the module docstring for the
    key): the value, serialized, determines a kernel's derivatives and their source."""
    parts = [package_version(), ca.__version__, repr(cache.CFLAGS), c_source.VERSION,
             value.serialize()]  # fmt: skip
    return f"{value.name()}-{hashlib.sha256(chr(0).join(parts).encode()).hexdigest()[:32]}"


def _load(kernel: NodeKernel, library) -> NodeKernel | None:
    """The kernel evaluated by ``library`` (verified), or None when it is wrong."""
    name = kernel.value.name()
    try:
        functions = [ca.external(f"{name}{suffix}", str(library)) for suffix in SUFFIXES]
    except RuntimeError:
        return None
    return kernel.with_functions(functions) if _agrees(kernel.value, functions[0]) else None


def _load_function(function: ca.Function, library) -> ca.Function | None:
    """``function`` evaluated by ``library`` (under its input and output names), or None when
    the library is wrong."""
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
        print(f"planar-biped: {message}", file=sys.stderr, flush=True)


def load_kernel(kernel: NodeKernel) -> NodeKernel:
    """``kernel`` compiled (from the cache, else built into it), or itself as the fallback."""
    return load_kernels([kernel])[0]


def load_kernels(kernels: list[NodeKernel]) -> list[NodeKernel]:
    """Each kernel compiled (:func:`load_kernel`); the missing libraries built together, in
    the background (the kernel itself meanwhile) unless ``PLANAR_BIPED_COMPILE=wait``."""
    if not compiling_enabled():
        return list(kernels)
    stems = [library_stem(k.value) for k in kernels]
    loaded = _cached(kernels, stems, _load, lambda kernel: kernel.functions, "kernel")
    return [got if got is not None else k for got, k in zip(loaded, kernels, strict=True)]


def in_cache(kernels: list[NodeKernel]) -> bool:
    """Some of ``kernels`` (held uncompiled) have a library in the cache now."""
    return any(cache.find(library_stem(k.value)) is not None for k in kernels)


def load_functions(functions: list[ca.Function]) -> list[ca.Function]:
    """Each (SX) function compiled like the kernels, or itself as the fallback: the sampling
    functions of a gait's dense check (the same numbers bit for bit, 2-3 times faster)."""
    if not compiling_enabled():
        return list(functions)
    stems = [library_stem(f) for f in functions]
    loaded = _cached(functions, stems, _load_function, lambda function: [function], "function")
    return [got if got is not None else f for got, f in zip(loaded, functions, strict=True)]


def compiled_function(function: ca.Function) -> ca.Function:
    """:func:`load_functions` of one function, kept once it is final (compiled, or given up)."""
    if function in _functions:
        return _functions[function]
    (got,) = load_functions([function])
    if got is not function or library_stem(function) not in _pending:
        _functions[function] = got
    return got


def _cached(items: list, stems: list[str], load, functions_of, kind: str) -> list:
    """Each item loaded from its library (``load(item, library)``); the missing ones' builds
    started (and waited for in ``wait`` mode). None where there is no library yet."""
    loaded = [_from_cache(item, stem, load) for item, stem in zip(items, stems, strict=True)]
    missing = [i for i, got in enumerate(loaded) if got is None and stems[i] not in _given_up]
    new = [i for i in missing if stems[i] not in _pending]
    if new:
        _start([(functions_of(items[i]), stems[i]) for i in new], kind)
    if missing and mode() == "wait":
        wait(f"compiling {len(missing)} {kind}(s)")
        loaded = [got if got is not None else _from_cache(item, stem, load)
                  for got, item, stem in zip(loaded, items, stems, strict=True)]  # fmt: skip
    return loaded


def _from_cache(item, stem: str, load):
    library = cache.find(stem)
    if library is None:
        return None
    got = load(item, library)
    if got is None:
        _given_up.add(stem)
        _notice(f"compiled kernel {library} failed its check; using uncompiled kernels")
    return got


def _start(jobs: list[tuple[list[ca.Function], str]], kind: str) -> None:
    """A build of ``jobs`` started, with one line saying what it builds and for how long."""
    stems = [stem for _, stem in jobs]
    try:
        build = cache.Build(jobs, nice=0 if mode() == "wait" else NICE, group=_lone())
    except cache.Unusable as exc:
        _given_up.update(stems)
        _notice(f"{exc}; using uncompiled kernels")
        return
    _pending.update(stems)
    if build.process is None:  # every one is being built by another process
        return
    _builds.append(build)
    if len(_builds) == 1 and not _state.get("registered"):
        atexit.register(_at_exit)
        _state["registered"] = True
    weight = sum(build.weights.values())
    names = ", ".join(stem.rsplit("-", 1)[0] for stem in build.stems)
    where = "" if mode() == "wait" else " in the background (uncompiled meanwhile)"
    print(f"planar-biped: compiling {len(build.stems)} {kind}(s) ({names}; {len(build.weights)} "
          f"C functions, {weight / 1e3:.0f}k operations) into {build.folder.parent}{where}, "
          f"about {clock(_estimate(weight))}; once per robot and setting", file=sys.stderr,
          flush=True)  # fmt: skip


def _lone() -> bool:
    """This process is not a worker of a process pool (a study's): its background build
    yields the CPUs to its solves in full (its session's group lowered too). A lone command
    has one solve or a few, which the build would only slow down (``optimize walking``'s
    uncompiled solve took twice as long beside it, on a loaded machine); a worker's build
    serves every point after it, so it keeps its share and lands early."""
    import multiprocessing

    return multiprocessing.parent_process() is None


def _estimate(weight: float) -> float:
    """[s] gcc's time for ``weight`` operations on this process's CPUs (about)."""
    return weight / (RATE * min(cache._cpus(), 2))


def generation() -> int:
    """A number that changes when a build of this process (or one it waits on) has ended and
    its libraries are in the cache: a caller holding uncompiled kernels loads them again."""
    for build in [b for b in _builds if b.done()]:
        _builds.remove(build)
        error = build.error()
        _pending.difference_update(build.stems)
        if error is not None:
            _given_up.update(build.stems)
            _notice(f"{error}; using uncompiled kernels")
        else:
            _state["generation"] += 1
    own = {stem for b in _builds for stem in b.stems}
    for stem in [s for s in _pending if s not in own]:  # another process builds it
        if cache.find(stem) is not None:
            _pending.discard(stem)
            _state["generation"] += 1
        elif not cache.building(stem):
            _pending.discard(stem)
            _given_up.add(stem)
    return _state["generation"]


def wait(label: str, *, others: bool = True) -> None:
    """Wait for this process's builds (and, with ``others``, those of other processes it
    waits on), a progress line every 1.5 s (redrawn on a terminal)."""
    meter = Meter(f"planar-biped: {label}")
    try:
        while True:
            generation()
            if not (_pending if others else _builds):
                break
            fractions = [b.fraction() for b in _builds]
            meter.update(sum(fractions) / len(fractions) if fractions else 0.0)
            meter.sleep()
    except BaseException:
        cache.stop_all()
        raise
    finally:
        meter.close()


def _at_exit() -> None:
    """At the end of the process: the running builds waited for (``wait`` mode), ended
    (after a Ctrl-C) or left to finish on their own for later runs (one line)."""
    generation()
    if not _builds:
        return
    if cache.INTERRUPTED:
        cache.stop_all()
    elif mode() == "wait":
        try:
            wait("finishing the compiled kernels", others=False)
        except KeyboardInterrupt:
            pass
    else:
        for build in _builds:
            build.detach()
        pids = ", ".join(str(b.process.pid) for b in _builds if b.process is not None)
        print(f"planar-biped: the compiled kernels are finished in the background (pid {pids});"
              " later runs use them", file=sys.stderr, flush=True)  # fmt: skip
