"""CSV tables of the run directory (DESIGN §5): read by column name, written atomically."""

from __future__ import annotations

import csv
import os
import sys
import tempfile
from pathlib import Path
from typing import Sequence

import numpy as np

from predyn.errors import InputError

CONTACT_COLUMNS = ("time", "foot", "link", "fx", "fy", "fz", "px", "py", "pz", "mz")
# every force on the body that is neither the ground's nor gravity on a body of model.urdf
LOAD_COLUMNS = ("time", "name", "link", "fx", "fy", "fz", "px", "py", "pz", "mx", "my", "mz")


def _rows(path: Path) -> tuple[list[str], list[list[str]]]:
    try:
        with open(path, newline="") as fh:
            rows = [r for r in csv.reader(fh) if r and not r[0].startswith("#")]
    except FileNotFoundError:
        raise InputError(str(path), "", "file not found") from None
    if not rows:
        raise InputError(str(path), "", "empty file, expected a header line and data rows")
    return [h.strip() for h in rows[0]], rows[1:]


def _check_fields(path: Path, header: list[str], rows: list[list[str]]) -> None:
    """InputError at the first data row whose number of fields is not the header's."""
    for k, r in enumerate(rows):
        if len(r) != len(header):
            raise InputError(str(path), f"line {k + 2}", f"has {len(r)} fields, the header has {len(header)}")


def _floats(path: Path, column: str, values: list[str], line0: int = 2, nan_ok: bool = False) -> np.ndarray:
    out = np.empty(len(values))
    for k, v in enumerate(values):
        try:
            out[k] = float(v)
        except ValueError:
            raise InputError(str(path), f"line {line0 + k}, column {column!r}", f"{v!r} is not a number") from None
    if np.any(np.isinf(out)) or not (nan_ok or np.all(np.isfinite(out))):
        raise InputError(str(path), f"column {column!r}", "contains a non-finite value")
    return out


def read_columns(path: Path, columns: Sequence[str]) -> np.ndarray:
    """Values (m, len(columns)) of a table whose header is exactly ``columns`` (NaN allowed: a
    quantity undefined at a sample, e.g. a centre of pressure with nothing on the ground)."""
    header, rows = _rows(path)
    if header != list(columns):
        raise InputError(str(path), "header", f"expected {','.join(columns)}")
    if not rows:
        raise InputError(str(path), "", "no data rows")
    _check_fields(path, header, rows)
    return np.column_stack([_floats(path, name, [r[i] for r in rows], nan_ok=True) for i, name in enumerate(header)])


def read_dof_table(path: Path, dof_names: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """``time`` (m,) and values (m, n_dof) in ``dof_names`` order, columns matched by name."""
    header, rows = _rows(path)
    wanted = ["time", *dof_names]
    missing = [c for c in wanted if c not in header]
    if missing:
        more = f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""
        raise InputError(str(path), "header", f"missing column {missing[0]!r}{more}; "
                         "expected 'time' and one column per DOF of the model")
    extra = [c for c in header if c not in wanted]
    if extra:
        print(f"predyn: note: {path}: ignoring columns not in the model: {', '.join(extra)}", file=sys.stderr)
    if not rows:
        raise InputError(str(path), "", "no data rows")
    _check_fields(path, header, rows)
    cols = {name: _floats(path, name, [r[i] for r in rows]) for i, name in enumerate(header) if name in wanted}
    return cols["time"], np.column_stack([cols[n] for n in dof_names])


def _read_wrench_rows(path: Path, columns: Sequence[str], words: Sequence[str]) -> list[dict]:
    """Rows of a table with ``columns`` as dicts: the ``words`` columns as strings, floats for the rest."""
    header, rows = _rows(path)
    missing = [c for c in columns if c not in header]
    if missing:
        raise InputError(str(path), "header", f"missing column {missing[0]!r}; expected {', '.join(columns)}")
    at = {c: header.index(c) for c in columns}
    _check_fields(path, header, rows)
    out = []
    for k, r in enumerate(rows):
        row = {c: r[at[c]].strip() for c in words}
        for c in columns:
            if c not in row:
                row[c] = float(_floats(path, c, [r[at[c]]], k + 2)[0])
        out.append(row)
    return out


def read_contacts(path: Path) -> list[dict]:
    """Rows of ``contacts.csv`` as dicts: time, foot, link (str) and floats for the rest."""
    return _read_wrench_rows(path, CONTACT_COLUMNS, ("foot", "link"))


def read_loads(path: Path) -> list[dict]:
    """Rows of ``loads.csv`` as dicts: name, link (str) and floats for the rest."""
    return _read_wrench_rows(path, LOAD_COLUMNS, ("name", "link"))


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


FILE_MODE = 0o666 & ~_umask()  # what open() would give a new file (mkstemp gives 0600)


def write_atomic(path: Path, content: str | bytes) -> None:
    """Write a file (text or bytes) so that readers see either the old content or the whole
    new one; it gets the permissions an ordinary new file would (readable by others under the
    usual umask)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with (os.fdopen(fd, "wb") if isinstance(content, bytes) else os.fdopen(fd, "w", newline="")) as fh:
            fh.write(content)
        os.chmod(tmp, FILE_MODE)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def table_text(header: Sequence[str], rows: np.ndarray | list[Sequence]) -> str:
    """CSV text with full float precision (repr), one header line."""
    lines = [",".join(header)]
    for row in rows:
        lines.append(",".join(v if isinstance(v, str) else repr(float(v)) for v in row))
    return "\n".join(lines) + "\n"
