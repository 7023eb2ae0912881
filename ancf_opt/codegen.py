"""Compile CasADi functions to C shared libraries, cached on disk by content hash.

A function's serialized form pins everything its code depends on, so the cache key is
its hash together with the compiler flags and the CasADi version; a second run of the same
scene loads the library instead of compiling it. The cache lives in ``$ANCF_OPT_CACHE``
or ``~/.cache/ancf_opt``.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

DEFAULT_FLAGS = ("-O0",)
"""-O0 compiles the 24-coordinate element tangent in about 1 s and runs it about 3.5x
faster than CasADi's virtual machine; -O1 is 1.7x faster again but takes 10 s to compile."""


def cache_directory() -> Path:
    """Where compiled libraries are kept."""
    return Path(os.environ.get("ANCF_OPT_CACHE", Path.home() / ".cache" / "ancf_opt"))


def compiler_available() -> bool:
    """True when a C compiler (gcc or cc) is on PATH."""
    return shutil.which("gcc") is not None or shutil.which("cc") is not None


def compiled(function: ca.Function, flags: tuple[str, ...] = DEFAULT_FLAGS) -> ca.Function:
    """The same function as a compiled external, built on first use and cached."""
    compiler = shutil.which("gcc") or shutil.which("cc")
    if compiler is None:
        raise RuntimeError("compiling element functions needs a C compiler (gcc or cc) on PATH")
    key = hashlib.sha256("\n".join([function.serialize(), " ".join(flags),
                                    ca.__version__]).encode()).hexdigest()[:20]
    name = function.name()
    library = cache_directory() / f"{name}_{key}.so"
    if not library.exists():
        library.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory() as work:
            source = Path(work) / f"{name}.c"
            generator = ca.CodeGenerator(source.name, {"with_header": False})
            generator.add(function)
            generator.generate(work + os.sep)
            partial = Path(work) / "lib.so"
            subprocess.run([compiler, "-shared", "-fPIC", *flags, str(source), "-o",
                            str(partial), "-lm"], check=True, capture_output=True)
            # Move into place atomically so a concurrent run never loads a partial file.
            tmp = library.with_suffix(f".{os.getpid()}.tmp")
            shutil.copyfile(partial, tmp)
            os.replace(tmp, library)
    return ca.external(name, str(library))
