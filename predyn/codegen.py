"""Generated C for CasADi Functions: compiled by gcc, cached on disk, loaded back.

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
    source = gen.dump()
    key = hashlib.sha256("\0".join([source, *flags]).encode()).hexdigest()[:24]
    library = cache_dir() / f"{name}_{key}.so"
    if not library.exists():
        try:
            _build(source, flags, library)
        except (OSError, subprocess.SubprocessError) as exc:
            lines = (getattr(exc, "stderr", None) or str(exc) or type(exc).__name__).strip().splitlines()
            reason = next((line for line in lines if "error" in line), lines[-1] if lines else "")
            message = f"predyn: gcc could not compile {name!r} ({reason}); using the uncompiled CasADi Function"
            warnings.warn(message, RuntimeWarning, stacklevel=2)
            return fn
    return ca.external(name, str(library))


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
