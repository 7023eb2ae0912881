"""Compile CasADi functions to C shared libraries, cached on disk by content hash.

A function's serialized form pins everything its code depends on, so the cache key is
its hash together with the compiler flags and the CasADi version; a second run of the same
scene loads the library instead of compiling it. The cache lives in ``$ANCF_OPT_CACHE``
or ``~/.cache/ancf_opt``.
"""
from __future__ import annotations

import contextlib
import ctypes
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

DEFAULT_FLAGS = ("-O0",)
"""-O0 compiles the 24-coordinate element tangent in about 1 s and runs it about 3.5x
faster than CasADi's virtual machine."""

NATIVE_FLAGS = ("-O1",)
"""For the ctypes-called element functions: -O1 compiles the structural tangent in about
3 s (once, then cached) and runs it about 2x faster than -O0; -O2 is no faster."""


def cache_directory() -> Path:
    """Where compiled libraries are kept."""
    return Path(os.environ.get("ANCF_OPT_CACHE", Path.home() / ".cache" / "ancf_opt"))


@contextlib.contextmanager
def temporary_cache():
    """Point the compiled-code cache at an empty temporary folder (to time cold builds)."""
    previous = os.environ.get("ANCF_OPT_CACHE")
    with tempfile.TemporaryDirectory() as cache:
        os.environ["ANCF_OPT_CACHE"] = cache
        try:
            yield Path(cache)
        finally:
            if previous is None:
                del os.environ["ANCF_OPT_CACHE"]
            else:
                os.environ["ANCF_OPT_CACHE"] = previous


class CompileError(RuntimeError):
    """Compiling or caching a library failed; callers fall back to CasADi's VM."""


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _loads_in_a_child(library: Path) -> bool:
    """Whether the library loads, tried in a child process: a broken shared object can
    kill the process that maps it (SIGBUS), and that must not be this one."""
    probe = subprocess.run([sys.executable, "-c", "import ctypes, sys; ctypes.CDLL(sys.argv[1])",
                            str(library)], capture_output=True, timeout=60)
    return probe.returncode == 0


def _write_atomically(path: Path, data: bytes) -> None:
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def compile_library(function: ca.Function, flags: tuple[str, ...] = DEFAULT_FLAGS) -> Path:
    """The shared library of ``function``'s generated C code, compiled on first use and
    cached by a hash of the serialized function, the flags and the CasADi version.

    A cached library is used only if its SHA-256 matches the one recorded when it was
    built (a truncated or overwritten file is rebuilt); a new library is loaded once in a
    child process before it enters the cache. CompileError when there is no compiler,
    the compiler fails or writes something that does not load, or the cache folder
    cannot be written."""
    compiler = shutil.which("gcc") or shutil.which("cc")
    if compiler is None:
        raise CompileError("no C compiler (gcc or cc) on PATH")
    key = hashlib.sha256("\n".join([function.serialize(), " ".join(flags),
                                    ca.__version__]).encode()).hexdigest()[:20]
    name = function.name()
    library = cache_directory() / f"{name}_{key}.so"
    checksum = library.with_name(library.name + ".sha256")
    try:
        if library.is_file() and checksum.is_file() and \
                checksum.read_text().strip() == _digest(library):
            return library
        library.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory() as work:
            source = Path(work) / f"{name}.c"
            generator = ca.CodeGenerator(source.name, {"with_header": False})
            generator.add(function)
            generator.generate(work + os.sep)
            built = Path(work) / "lib.so"
            try:
                subprocess.run([compiler, "-shared", "-fPIC", *flags, str(source), "-o",
                                str(built), "-lm"], check=True, capture_output=True,
                               timeout=3600)
            except subprocess.CalledProcessError as err:
                raise CompileError(f"{Path(compiler).name} failed: "
                                   f"{err.stderr.decode(errors='replace')[-300:]}") from None
            if not built.is_file() or not _loads_in_a_child(built):
                raise CompileError(f"{Path(compiler).name} wrote a library that does not load")
            data = built.read_bytes()
        # The library first, then its checksum: a reader never trusts a partial library.
        _write_atomically(library, data)
        _write_atomically(checksum, hashlib.sha256(data).hexdigest().encode())
    except OSError as err:
        raise CompileError(f"compiled-code cache {cache_directory()}: "
                           f"{err.strerror or err}") from None
    return library


class NativeFunction:
    """A CasADi function compiled to C and called through ctypes on numpy arrays.

    Calling a CasADi Function from Python converts every input to DM and every output
    back through Python lists; for the element functions of a Newton iteration that costs
    more than the arithmetic. Here inputs are float64 arrays of each input's (dense)
    shape, outputs are fresh dense arrays, and nothing else is converted.
    """

    def __init__(self, function: ca.Function, flags: tuple[str, ...] = NATIVE_FLAGS):
        inputs = [ca.MX.sym(function.name_in(i), function.sparsity_in(i))
                  for i in range(function.n_in())]
        outputs = function.call(inputs)
        dense = ca.Function(f"native_{function.name()}", inputs,
                            [ca.densify(o) for o in outputs])
        library = compile_library(dense, flags)
        try:
            self._library = ctypes.CDLL(str(library))
        except OSError as err:
            raise CompileError(f"{library}: does not load: {err}") from None
        name = dense.name()
        self._eval = getattr(self._library, name)
        self._eval.restype = ctypes.c_int
        sizes = [ctypes.c_longlong() for _ in range(4)]
        work = getattr(self._library, f"{name}_work")
        work(*[ctypes.byref(v) for v in sizes])
        n_arg, n_res, n_iw, n_w = (v.value for v in sizes)
        self._args = (ctypes.c_void_p * max(n_arg, 1))()
        self._res = (ctypes.c_void_p * max(n_res, 1))()
        self._iw = np.zeros(max(n_iw, 1), dtype=np.int64)
        self._w = np.zeros(max(n_w, 1))
        self._in_shapes = [dense.sparsity_in(i).shape for i in range(dense.n_in())]
        self._out_shapes = [dense.sparsity_out(i).shape for i in range(dense.n_out())]
        self._n_in = dense.n_in()

    def __call__(self, *inputs):
        arrays = []
        for k, (value, shape) in enumerate(zip(inputs, self._in_shapes)):
            a = np.asfortranarray(np.broadcast_to(np.asarray(value, dtype=float), shape))
            arrays.append(a)
            self._args[k] = a.ctypes.data
        outputs = [np.empty(shape, order="F") for shape in self._out_shapes]
        for k, out in enumerate(outputs):
            self._res[k] = out.ctypes.data
        status = self._eval(self._args, self._res, self._iw.ctypes.data_as(ctypes.c_void_p),
                            self._w.ctypes.data_as(ctypes.c_void_p), 0)
        if status:
            raise RuntimeError(f"compiled function failed with status {status}")
        return outputs[0] if len(outputs) == 1 else tuple(outputs)
