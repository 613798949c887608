"""Writing results so that nothing is ever half-written (temp file, then atomic rename), no
value can crash the writer (NaN and infinity become JSON null, text that is not valid Unicode is
written escaped) and no known key reaches a file."""

from __future__ import annotations

import csv
import errno
import io
import json
import os
import tempfile
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from qlap_cli.errors import QlapError
from qlap_cli.serialize import jsonable


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so that readers see the old file or the new one, never a part.

    Known keys are scrubbed first; a lone surrogate (text decoded from bad bytes) is written as
    its ``\\udcxx`` escape instead of failing the write.
    """
    from qlap_cli import keys

    text = keys.scrub(text)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as err:
        raise write_error(path, err) from None
    try:
        # mkstemp makes the file private; results are ordinary files, so honour the umask.
        os.chmod(tmp, 0o666 & ~_umask())
        with os.fdopen(fd, "w", encoding="utf-8", errors="backslashreplace", newline="") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except OSError as err:
        Path(tmp).unlink(missing_ok=True)
        raise write_error(path, err) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_error(path: Path, err: OSError) -> QlapError:
    """One line for a file qlap could not write: the path, the reason, the fix (the old file,
    if any, is left as it was)."""
    full = err.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)
    fix = "free some disk space" if full else "choose a folder you can write to"
    return QlapError(
        f"{path}: cannot write it ({err.strerror or type(err).__name__}); {fix} and rerun"
    )


def atomic_write_with(path: Path, write: Any) -> None:
    """``write(tmp)`` to a hidden file beside ``path`` (same suffix, so a format chosen by
    name is kept), then renamed over it: a picture is whole or absent, and a failure to write
    it is :func:`write_error`'s one line."""
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    try:
        write(tmp)
        os.replace(tmp, path)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise write_error(path, err) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def json_text(data: Any) -> str:
    """``data`` as indented, standard JSON: numpy values plain, NaN and infinity as null."""
    return json.dumps(jsonable(data), indent=2, allow_nan=False)


def write_json(path: Path, data: Any) -> None:
    atomic_write_text(path, json_text(data) + "\n")


#: What makes a spreadsheet read a cell as a formula (or start one): such text is written
#: with a leading ``'``, which spreadsheets hide and read as "this is text".
FORMULA_STARTS = ("=", "+", "-", "@", "\t", "\r")


def inert_cell(value: Any) -> Any:
    """``value`` as a CSV cell no spreadsheet evaluates: text starting with a formula
    character, or with ``'`` itself (so that reading back is exact), gets a leading ``'``.
    Numbers are left alone (``-0.5`` stays a number); :func:`read_cell` undoes it."""
    if isinstance(value, str) and value.startswith((*FORMULA_STARTS, "'")):
        return f"'{value}"
    return value


def read_cell(text: str) -> str:
    """A text cell as it was before :func:`inert_cell`."""
    return text[1:] if text.startswith("'") else text


def csv_text(rows: Iterable[Mapping[str, Any]]) -> str:
    """``rows`` as CSV (header from the first row), every text cell inert (:func:`inert_cell`)."""
    rows = list(rows)
    buffer = io.StringIO()
    if rows:
        writer = csv.DictWriter(buffer, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        writer.writerows({k: inert_cell(v) for k, v in row.items()} for row in rows)
    return buffer.getvalue()


def output_dir(path: str | Path, flag: str = "--out") -> Path:
    """``path`` as a directory that exists and is writable, or a one-line error."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise QlapError(f"{flag} {out}: exists and is not a directory; pass a directory path")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise QlapError(f"{flag} {out}: cannot create the directory ({err.strerror})") from None
    if not writable(out):
        raise QlapError(f"{flag} {out}: is not writable; choose another directory")
    return out


def writable(directory: Path) -> bool:
    """Whether a file can be created in ``directory`` (tried, not only asked: permissions say
    yes to root on a read-only file system's folder and on a folder root may not write)."""
    if not os.access(directory, os.W_OK):
        return False
    try:
        fd, probe = tempfile.mkstemp(dir=directory, prefix=".qlap-probe-")
    except OSError:
        return False
    os.close(fd)
    os.unlink(probe)
    return True
