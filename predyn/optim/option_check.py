"""A task's ``solver.options`` checked before any work: IPOPT and CasADi's SQP method are
asked to take them on a one-variable problem, so a misspelt option or a value out of its
range is refused at once (exit code 2, the option and what the solver allows named)
instead of after the first guess's half minute.

SNOPT's options are not checked here: Drake passes them through, and SNOPT reads them
only when it solves.
"""

from __future__ import annotations

import ctypes
import io
import os
import sys
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager, redirect_stderr, redirect_stdout
from dataclasses import replace

import casadi as ca

from predyn.errors import InputError
from predyn.optim.solvers import casadi_options
from predyn.task.config import SolverOptions


_LIBC = ctypes.CDLL(None)


@contextmanager
def _captured_output() -> Iterator[Callable[[], str]]:
    """What this process prints while the block runs — through Python's streams (where
    CasADi sends its solvers' messages) and through file descriptors 1 and 2 (C code) —
    is kept from the terminal; the yielded function reads it."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    python_said = io.StringIO()
    with tempfile.TemporaryFile("w+") as sink, redirect_stdout(python_said), redirect_stderr(python_said):
        os.dup2(sink.fileno(), 1)
        os.dup2(sink.fileno(), 2)

        def read() -> str:
            _LIBC.fflush(None)  # C's stdio buffers
            sink.seek(0)
            return python_said.getvalue() + sink.read()

        try:
            yield read
        finally:
            _LIBC.fflush(None)
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])


def _refusal(options: SolverOptions) -> str | None:
    """What the solver said when it refused ``options`` on a one-variable problem; None
    when it took them."""
    x = ca.MX.sym("x")
    with _captured_output() as said:
        try:
            ca.nlpsol("option_check", options.name, {"x": x, "f": x**2, "g": x}, casadi_options(options))
            return None
        except RuntimeError as exc:
            return _explained(said(), str(exc).strip().splitlines()[-1])


def _explained(said: str, error: str) -> str:
    """IPOPT's own reason where it printed one (a value that is not a valid setting, with
    the option's valid settings or range), else the error's last line without CasADi's path."""
    lines = [line.rstrip() for line in said.splitlines()]
    if not any("is not a valid setting" in line for line in lines):
        return error.split(": ", 1)[-1] if error.startswith("...") else error
    if "Valid Settings:" in lines:
        first = lines.index("Valid Settings:") + 1
        settings = [line.split()[0] for line in lines[first:] if line.startswith("\t") and line.split()]
        return f"not a valid setting; allowed: {', '.join(settings)}"
    bounds = next((line for line in lines if "<" in line and "(" in line), None)
    if bounds is None:
        return "not a valid setting"
    return f"not a valid setting; allowed: {bounds} (IPOPT's notation: the default in parentheses)"


def check_solver_options(options: SolverOptions, source: str) -> None:
    """Raise InputError naming ``source`` (the task file) and the first option of
    ``solver.options`` that IPOPT or sqpmethod refuses, with the solver's reason."""
    if options.name == "snopt" or not options.options:
        return
    together = _refusal(options)
    if together is None:
        return
    for key, value in options.options.items():  # which one: each alone on predyn's own settings
        reason = _refusal(replace(options, options={key: value}))
        if reason is not None:
            raise InputError(source, f"solver.options.{key}", f"{options.name} refuses {value!r}: {reason}")
    raise InputError(source, "solver.options", f"{options.name} refuses these options together: {together}")
