"""C for CasADi Functions and predyn's own kernels: compiled by gcc, cached on disk, loaded back.

The library of a Function is keyed by the SHA-256 of its generated C source and the gcc
flags, kept in ``$PREDYN_CACHE_DIR`` (else ``~/.cache/predyn``) and written atomically.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import casadi as ca


def cache_dir() -> Path:
    """Where compiled libraries live: ``$PREDYN_CACHE_DIR``, else ``~/.cache/predyn``."""
    return Path(os.environ.get("PREDYN_CACHE_DIR") or Path.home() / ".cache" / "predyn")


def compile_function(fn: ca.Function, *, flags: tuple[str, ...] = ("-O2",), jacobian: bool = False) -> ca.Function:
    """``fn`` as C compiled by gcc into a shared library, loaded with ``ca.external``.

    The library is cached in :func:`cache_dir` under a name keyed by the SHA-256 of the
    generated C source and ``flags``; a later call (any process) with the same function
    and flags loads it without compiling. The file is written atomically (compiled to a
    temporary name in the same directory, then ``os.replace``). With ``jacobian`` the
    library also holds ``fn``'s Jacobian, which CasADi then uses for its derivatives.
    If gcc is missing or fails, warns once and returns ``fn`` itself, uncompiled.
    """
    name = fn.name()
    gen = ca.CodeGenerator(f"{name}.c")
    gen.add(fn)
    if jacobian:  # ca.external finds "jac_<name>" in the library and uses it for derivatives
        gen.add(fn.jacobian())
    try:
        library_path = library(name, gen.dump(), flags)
    except CompileError as exc:
        warnings.warn(f"predyn: {exc}; using the uncompiled CasADi Function", RuntimeWarning, stacklevel=2)
        return fn
    return ca.external(name, str(library_path))


class CompileError(OSError):
    """gcc is missing or could not compile a source."""


def library(name: str, source: str, flags: tuple[str, ...]) -> Path:
    """The shared library of C ``source`` compiled with ``flags``: from :func:`cache_dir`, keyed by
    the SHA-256 of the source and flags, compiled there first if missing (:class:`CompileError`)."""
    key = hashlib.sha256("\0".join([source, *flags]).encode()).hexdigest()[:24]
    path = cache_dir() / f"{name}_{key}.so"
    if not path.exists():
        try:
            _build(source, flags, path)
        except (OSError, subprocess.SubprocessError) as exc:
            lines = (getattr(exc, "stderr", None) or str(exc) or type(exc).__name__).strip().splitlines()
            reason = next((line for line in lines if "error" in line), lines[-1] if lines else "")
            raise CompileError(f"gcc could not compile {name!r} ({reason})") from exc
    return path


def _build(source: str, flags: tuple[str, ...], library: Path) -> None:
    """Compile C ``source`` into ``library`` (temporary file + ``os.replace``)."""
    gcc = shutil.which("gcc")
    if gcc is None:
        raise OSError("gcc not found on PATH")
    library.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=library.parent, prefix=".build-") as tmp:
        c_file, out = Path(tmp) / "source.c", Path(tmp) / "library.so"
        c_file.write_text(source)
        cmd = [gcc, *flags, "-shared", "-fPIC", "-o", str(out), str(c_file), "-lm"]
        subprocess.run(cmd, check=True, capture_output=True, text=True)
        os.replace(out, library)
