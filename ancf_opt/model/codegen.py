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
import logging
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path

import casadi as ca
import numpy as np

DEFAULT_FLAGS = ("-O0",)
"""-O0 compiles the 24-coordinate element tangent in about 1 s and runs it about 3.5x
faster than CasADi's virtual machine."""

def _has_avx2_fma() -> bool:
    """Whether this x86-64 CPU has AVX2 and FMA (Linux: /proc/cpuinfo), i.e. runs code
    compiled for x86-64-v3."""
    if platform.machine() not in ("x86_64", "AMD64"):
        return False
    try:
        flags = Path("/proc/cpuinfo").read_text().split()
    except OSError:
        return False
    return all(f in flags for f in ("avx2", "fma", "bmi2", "movbe"))


NATIVE_FLAGS = ("-O3", "-march=x86-64-v3") if _has_avx2_fma() else ("-O1",)
"""For the ctypes-called element functions. With AVX2 and FMA, -O3 for x86-64-v3 runs the
16-element structural tangent in 84 us against 115 us at -O1 (-O2 and -O3 alone: 110 and
113 us), compiling in about 4.5 s once (then cached; the flags are part of the cache key,
so a CPU without these instructions never loads such a library). Elsewhere -O1, about
2x faster than -O0."""


def cache_directory() -> Path:
    """Where compiled libraries are kept: ``$ANCF_OPT_CACHE`` when it names a folder (an
    empty value names none, and would be the working folder), else ~/.cache/ancf_opt."""
    return Path(os.environ.get("ANCF_OPT_CACHE", "").strip() or
                Path.home() / ".cache" / "ancf_opt")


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


LOG = logging.getLogger("ancf_opt.compile")
"""Says (once per process, at INFO) that a run compiles; the command line shows it."""

_ANNOUNCED: list[str] = []

_KEY_PREFIX = "ancf_opt cache key "
_KEY_MARKER = _KEY_PREFIX + "{key}"
_KEY_SOURCE = ("\n__attribute__((used, visibility(\"default\"))) const char "
               "ancf_opt_cache_key[] = \"" + _KEY_MARKER + "\";\n")
"""The cache key, compiled into the library as a string: a library is loaded only where
its bytes hold its own key (one of another function's, copied under this name with
its checksum file, held another key and was loaded: a segfault or a wrong answer)."""


def compile_library(function: ca.Function, flags: tuple[str, ...] = DEFAULT_FLAGS,
                    extra_source: str = "") -> Path:
    """The shared library of ``function``'s generated C code, compiled on first use and
    cached by a hash of the serialized function, the flags and the CasADi version.

    ``extra_source`` is C appended to the generated file (it may call the function).
    A cached library is used only if its SHA-256 matches the one recorded when it was
    built and its bytes hold its own cache key (:data:`_KEY_SOURCE`; a truncated,
    overwritten or foreign file is rebuilt, with a warning); a new library is loaded once in a
    child process before it enters the cache. CompileError when there is no compiler,
    the compiler fails or writes something that does not load, or the cache folder
    cannot be written."""
    compiler = shutil.which("gcc") or shutil.which("cc")
    if compiler is None:
        raise CompileError("no C compiler (gcc or cc) on PATH")
    key = hashlib.sha256("\n".join([function.serialize(), " ".join(flags), extra_source,
                                    ca.__version__]).encode()).hexdigest()[:20]
    name = function.name()
    library = cache_directory() / f"{name}_{key}.so"
    checksum = library.with_name(library.name + ".sha256")
    marker = _KEY_MARKER.format(key=key).encode()
    try:
        if library.is_file() and checksum.is_file():
            data = library.read_bytes()
            verified = checksum.read_text().strip() == hashlib.sha256(data).hexdigest()
            if verified and marker in data:
                return library
            # Damaged, or another function's library under this one's name (the checksum
            # file vouches for the bytes, the embedded key for their function); one built
            # before keys were embedded is rebuilt without a word.
            if not verified or _KEY_PREFIX.encode() in data:
                warnings.warn(f"compiled-code cache: {library.name} is not the library of "
                              f"this function (damaged, or another one's); building it "
                              f"again", RuntimeWarning, stacklevel=2)
        library.parent.mkdir(parents=True, exist_ok=True)
        if not _ANNOUNCED:
            _ANNOUNCED.append(name)
            LOG.info("compiling the model's functions to C: once per model and machine, "
                     "then kept in %s (a first run can take a minute or more)",
                     cache_directory())
        with tempfile.TemporaryDirectory() as work:
            source = Path(work) / f"{name}.c"
            generator = ca.CodeGenerator(source.name, {"with_header": False})
            generator.add(function)
            generator.generate(work + os.sep)
            with source.open("a") as f:
                f.write(extra_source + _KEY_SOURCE.format(key=key))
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


_ASSEMBLY_DRIVER = """
static const casadi_int {name}_in_size[{n_in}] = {{{in_sizes}}};
static const casadi_int {name}_out_size[{n_out}] = {{{out_sizes}}};
CASADI_SYMBOL_EXPORT int {name}_assemble(casadi_int n, const casadi_real** arg,
    const casadi_int* arg_step, const casadi_int** gather, casadi_real** res,
    const casadi_int* res_step, const casadi_int** scatter, const casadi_real** weight,
    const casadi_real* scale, casadi_int* iw, casadi_real* w) {{
  const casadi_real* a[{sz_arg}];
  casadi_real* r[{sz_res}];
  casadi_real in_buffer[{in_total}], out_buffer[{out_total}];
  casadi_int k, j, offset, index;
  int i, flag;
  for (k = 0; k < n; ++k) {{
    for (i = 0, offset = 0; i < {n_in}; offset += {name}_in_size[i], ++i) {{
      if (gather[i]) {{
        for (j = 0; j < {name}_in_size[i]; ++j)
          in_buffer[offset + j] = arg[i][gather[i][k * {name}_in_size[i] + j]];
        a[i] = in_buffer + offset;
      }} else a[i] = arg[i] + k * arg_step[i];
    }}
    for (i = 0, offset = 0; i < {n_out}; offset += {name}_out_size[i], ++i)
      r[i] = scatter[i] ? out_buffer + offset : res[i] + k * res_step[i];
    flag = {name}(a, r, iw, w, 0);
    if (flag) return flag;
    for (i = 0, offset = 0; i < {n_out}; offset += {name}_out_size[i], ++i) {{
      if (!scatter[i]) continue;
      for (j = 0; j < {name}_out_size[i]; ++j) {{
        index = scatter[i][k * {name}_out_size[i] + j];
        if (index < 0) continue;
        res[i][index] += weight[i] ? scale[i] * weight[i][k * {name}_out_size[i] + j]
                                     * out_buffer[offset + j]
                                   : scale[i] * out_buffer[offset + j];
      }}
    }}
  }}
  return 0;
}}
"""
"""A loop over the instances of a function, with the count as data, and with the gather
and scatter of an assembly: input i of instance k is arg[i][gather[i][k size_i + j]]
(j < size_i) where gather[i] is given, else read at arg[i] + k arg_step[i] (step 0: the
same value for all); output i is added, times scale[i], at res[i][scatter[i][k size_i +
j]] (skipped where that index is negative) where scatter[i] is given, else written at
res[i] + k res_step[i]; a scattered entry is also multiplied by weight[i][k size_i + j]
where weight[i] is given (a constrained dof map). The generated function uses
a[n_in..sz_arg), r[n_out..sz_res) as scratch."""


class NativeFunction:
    """A CasADi function compiled to C and called through ctypes on numpy arrays, mapped
    over any number of instances (elements, loads) by one library.

    ``function`` is the single-instance function. A call takes, per input, an array of
    the input's shape or with its columns repeated n times, (rows, cols n) (a single
    instance is broadcast to all), and returns per output a fresh (rows, cols n) array:
    what ``function.map(n)`` returns, with n taken from the inputs, so a new mesh size
    needs no new library. Calling a CasADi Function from Python converts every input to
    DM and every output back through Python lists; for the element functions of a Newton
    iteration that costs more than the arithmetic. Here nothing else is converted, and an
    input that is already a Fortran-ordered float64 array is not copied.
    """

    def __init__(self, function: ca.Function, flags: tuple[str, ...] = NATIVE_FLAGS):
        inputs = [ca.MX.sym(function.name_in(i), function.sparsity_in(i))
                  for i in range(function.n_in())]
        outputs = function.call(inputs)
        dense = ca.Function(f"native_{function.name()}", inputs,
                            [ca.densify(o) for o in outputs])
        name = dense.name()
        in_sizes = [dense.nnz_in(i) for i in range(dense.n_in())]
        out_sizes = [dense.nnz_out(i) for i in range(dense.n_out())]
        sizes = dict(name=name, n_in=dense.n_in(), n_out=dense.n_out(),
                     sz_arg=max(dense.sz_arg(), 1), sz_res=max(dense.sz_res(), 1))
        driver = _ASSEMBLY_DRIVER.format(
            **sizes, in_sizes=", ".join(map(str, in_sizes)),
            out_sizes=", ".join(map(str, out_sizes)),
            in_total=max(sum(in_sizes), 1), out_total=max(sum(out_sizes), 1))
        library = compile_library(dense, flags, driver)
        try:
            self._library = ctypes.CDLL(str(library))
        except OSError as err:
            raise CompileError(f"{library}: does not load: {err}") from None
        self._assemble = getattr(self._library, f"{name}_assemble")
        self._assemble.restype = ctypes.c_int
        self._assemble.argtypes = [ctypes.c_longlong] + [ctypes.c_void_p] * 10
        self.in_sizes, self.out_sizes = in_sizes, out_sizes
        sizes = [ctypes.c_longlong() for _ in range(4)]
        work = getattr(self._library, f"{name}_work")
        work(*[ctypes.byref(v) for v in sizes])
        n_arg, n_res, n_iw, n_w = (v.value for v in sizes)
        self._args = (ctypes.c_void_p * max(n_arg, 1))()
        self._res = (ctypes.c_void_p * max(n_res, 1))()
        self._arg_step = np.zeros(max(n_arg, 1), dtype=np.int64)
        self._res_step = np.zeros(max(n_res, 1), dtype=np.int64)
        self._iw = np.zeros(max(n_iw, 1), dtype=np.int64)
        self._w = np.zeros(max(n_w, 1))
        self._in_shapes = [dense.sparsity_in(i).shape for i in range(dense.n_in())]
        self._out_shapes = [dense.sparsity_out(i).shape for i in range(dense.n_out())]
        self._res_step[:len(self._out_shapes)] = [r * c for r, c in self._out_shapes]
        self._no_index = (ctypes.c_void_p * max(dense.n_in(), dense.n_out(), 1))()   # NULLs
        self._unit_scales = np.ones(max(dense.n_out(), 1))

    def __call__(self, *inputs):
        arrays, count = [], 1
        for value, (rows, cols) in zip(inputs, self._in_shapes):
            a = np.asarray(value, dtype=float)
            a = a.reshape(rows, -1, order="F") if a.size % max(rows * cols, 1) == 0 \
                else np.broadcast_to(a, (rows, cols))
            arrays.append(np.asfortranarray(a))
            instances = a.shape[1] // max(cols, 1)
            if instances != 1:
                if count not in (1, instances):
                    raise ValueError(f"inputs for {count} and {instances} instances")
                count = instances
        for k, (a, (rows, cols)) in enumerate(zip(arrays, self._in_shapes)):
            self._args[k] = a.ctypes.data
            self._arg_step[k] = rows * cols if a.shape[1] != cols else 0
        outputs = [np.empty((rows, cols * count), order="F") for rows, cols in self._out_shapes]
        for k, out in enumerate(outputs):
            self._res[k] = out.ctypes.data
        # The assembly loop without gathers or scatters is the plain map over instances.
        status = self._assemble(count, ctypes.addressof(self._args), self._arg_step.ctypes.data,
                                ctypes.addressof(self._no_index), ctypes.addressof(self._res),
                                self._res_step.ctypes.data, ctypes.addressof(self._no_index),
                                ctypes.addressof(self._no_index),
                                self._unit_scales.ctypes.data, self._iw.ctypes.data,
                                self._w.ctypes.data)
        if status:
            raise RuntimeError(f"compiled function failed with status {status}")
        return outputs[0] if len(outputs) == 1 else tuple(outputs)

    def assembly(self, count: int, gathers, scatters, inputs, outputs,
                 scales=None, weights=None) -> "Assembly":
        """A loop over ``count`` instances bound to index arrays and buffers (the assembly
        driver): gathers[i], an int array (count, size of input i) of positions in input
        i's array, or None for an input read directly; scatters[j], an int array (count,
        size of output j) of positions in output j's array (negative: dropped), or None
        for an output written per instance; scales[j] multiplies a scattered output
        (default 1); weights[j], None or a float array shaped as scatters[j], multiplies
        each scattered entry. ``inputs`` and ``outputs`` hold the arrays the loop always
        uses, None where the call passes one (in order: inputs first)."""
        return Assembly(self, count, gathers, scatters, inputs, outputs, scales, weights)


def _index_array(index, count: int, size: int) -> np.ndarray | None:
    if index is None:
        return None
    out = np.ascontiguousarray(index, dtype=np.int64)
    if out.size != count * size:
        raise ValueError(f"index array of {out.size} entries for {count} instances of size {size}")
    return out


def _weight_array(weight, count: int, size: int) -> np.ndarray:
    out = np.ascontiguousarray(weight, dtype=float)
    if out.size != count * size:
        raise ValueError(f"weight array of {out.size} entries for {count} instances of size {size}")
    return out


class Assembly:
    """A NativeFunction's instance loop with fixed gathers, scatters and buffers, called
    on numpy arrays without conversions. Every array must be float64 and contiguous (a
    direct input or output in Fortran order, (rows, cols count)); a bound array is used
    in place, so changes to it are seen; scattered outputs are added to, so the caller
    zeroes them."""

    def __init__(self, native: NativeFunction, count: int, gathers, scatters, inputs,
                 outputs, scales=None, weights=None):
        self._native, self.count = native, count
        gathers = [_index_array(g, count, n) for g, n in zip(gathers, native.in_sizes)]
        scatters = [_index_array(s, count, n) for s, n in zip(scatters, native.out_sizes)]
        weights = [None if w is None else _weight_array(w, count, n) for w, n in
                   zip(weights or [None] * len(scatters), native.out_sizes)]
        self._kept = [gathers, scatters, weights, list(inputs), list(outputs)]
        self._gather_pointers = (ctypes.c_void_p * len(gathers))(
            *[None if g is None else g.ctypes.data for g in gathers])
        self._scatter_pointers = (ctypes.c_void_p * len(scatters))(
            *[None if s is None else s.ctypes.data for s in scatters])
        self._weight_pointers = (ctypes.c_void_p * len(scatters))(
            *[None if w is None else w.ctypes.data for w in weights])
        self._scales = np.array([1.0] * len(scatters) if scales is None else scales,
                                dtype=float)
        self._args = (ctypes.c_void_p * len(gathers))()
        self._res = (ctypes.c_void_p * len(scatters))()
        self._arg_step = np.zeros(len(gathers), dtype=np.int64)
        self._res_step = np.array(native.out_sizes, dtype=np.int64)
        self._free = []   # (pointer array, slot, size or None for an output) per call argument
        for k, (a, size) in enumerate(zip(inputs, native.in_sizes)):
            if a is None:
                self._free.append((self._args, k, size))
            else:
                self._args[k] = a.ctypes.data
                self._arg_step[k] = size if a.size != size else 0
        for k, a in enumerate(outputs):
            if a is None:
                self._free.append((self._res, k, None))
            else:
                self._res[k] = a.ctypes.data
        self._call = (native._assemble, count, ctypes.addressof(self._args),
                      self._arg_step.ctypes.data, ctypes.addressof(self._gather_pointers),
                      ctypes.addressof(self._res), self._res_step.ctypes.data,
                      ctypes.addressof(self._scatter_pointers),
                      ctypes.addressof(self._weight_pointers), self._scales.ctypes.data,
                      native._iw.ctypes.data, native._w.ctypes.data)

    def __call__(self, *arrays) -> None:
        """Evaluate with ``arrays`` in the unbound slots (inputs, then outputs)."""
        for a, (pointers, k, size) in zip(arrays, self._free):
            pointers[k] = a.ctypes.data
            if size is not None:
                self._arg_step[k] = size if a.size != size else 0
        function, *arguments = self._call
        status = function(*arguments)
        if status:
            raise RuntimeError(f"compiled function failed with status {status}")
