"""Atomic output: every file and run folder missionsim writes appears whole or not at all.

Each writer writes to a temporary file in the destination folder and renames it over the
target (``os.replace`` is atomic on POSIX and Windows), so an interrupted run never leaves
a half-written file that looks complete. :func:`atomic_dir` does the same for a whole
folder of outputs, and :func:`resumable_dir` for the folder of a command that resumes
(its work folder is kept when interrupted). Files and folders are created with the usual
modes (0666 / 0777) less the process's umask, exactly as ``open(path, "w")`` and ``mkdir``
would, so colleagues on a shared disk can read them when the umask allows it.

JSON is strict (RFC 8259): NaN and infinities, which have no JSON spelling, are written as
``null`` (:func:`jsonable`).
"""

from __future__ import annotations

import contextlib
import glob
import json
import math
import os
import secrets
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pandas is imported by the writers that need it (a light CLI start)
    import pandas as pd


def _temporary_name(path: Path) -> Path:
    """A fresh hidden name beside ``path``: ``.NAME.<pid>-<random>.tmp``."""
    return path.with_name(f".{path.name}.{os.getpid()}-{secrets.token_hex(4)}.tmp")


def _create_file(path: Path) -> Path:
    """Create an empty temporary file beside ``path`` (mode 0666 less the umask)."""
    while True:
        tmp = _temporary_name(path)
        try:
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
        except FileExistsError:  # pragma: no cover - 32 random bits collided
            continue
        return tmp


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it over ``path`` on success."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp_path = _create_file(path)
    try:
        yield tmp_path
        os.replace(tmp_path, path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


class OutputError(Exception):
    """An output folder cannot be written (it holds something else, or is not a folder)."""


@contextlib.contextmanager
def atomic_dir(path: str | os.PathLike, *, replaceable=lambda folder: False
               ) -> Iterator[Path]:
    """Yield a fresh temporary folder beside ``path``; on success it becomes ``path``.

    The outputs are written into the temporary folder, which is renamed to ``path`` as a
    whole, so ``path`` is either complete or absent, never half-written. An existing
    ``path`` is replaced only if it is empty or ``replaceable(path)`` says it holds
    earlier outputs of the same kind; otherwise :class:`OutputError` is raised before
    anything is written. The replaced folder is renamed aside before the new one moves in,
    then deleted, so a kill in between leaves ``path`` absent (and a hidden
    ``.NAME.*.old`` beside it), never a mixture. On failure the temporary folder is
    removed. Temporary folders left by killed processes are removed on the next call.
    """
    tmp = _prepare_dir(Path(path), replaceable)
    path = Path(path)
    try:
        yield tmp
        _move_in(tmp, path)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


@contextlib.contextmanager
def resumable_dir(path: str | os.PathLike, *, replaceable=lambda folder: False
                  ) -> Iterator[Path]:
    """Yield the work folder ``.NAME.partial`` beside ``path``; on success it becomes
    ``path``. For commands that resume (a study's sweeps): ``path`` is either complete or
    absent, as with :func:`atomic_dir`, but an interrupted command keeps its work folder,
    and the same command run again continues from it. A complete earlier ``path`` that
    ``replaceable`` accepts is moved back into the work folder first (so a rerun resumes
    from, and only adds to, the finished work; if the command then fails before changing
    anything, for example because the earlier work was of another study, ``path`` is put
    back as it was). Raises :class:`OutputError` before anything is written if ``path``
    cannot be written.
    """
    path = Path(path)
    work = path.with_name(f".{path.name}.partial")
    _check_target(path, replaceable)
    path.parent.mkdir(parents=True, exist_ok=True)
    _remove_abandoned(path)
    if work.exists() and not work.is_dir():
        raise OutputError(f"{work}: exists and is not a folder")
    earlier = None
    if not work.exists():
        if path.is_dir():
            os.replace(path, work)  # resume from (and rewrite) the earlier outputs
            earlier = _listing(work)
        else:
            work.mkdir(exist_ok=True)  # 0777 less the umask
    try:
        yield work
    except BaseException as exc:
        if earlier is not None and _listing(work) == earlier:
            os.replace(work, path)  # nothing changed: the earlier outputs stay where they were
            if isinstance(exc, OutputError):  # name the folder as the user knows it
                raise type(exc)(str(exc).replace(str(work), str(path))) from exc
        with contextlib.suppress(OSError):
            work.rmdir()  # only if nothing was written: no empty work folder is left
        raise
    _move_in(work, path)


def _listing(folder: Path) -> set:
    """(relative path, size, mtime) of every file under ``folder``; an empty file (a lock
    file, reopened by every command) counts by its name only."""
    out = set()
    for entry in folder.rglob("*"):
        with contextlib.suppress(OSError):
            st = entry.stat()
            out.add((str(entry.relative_to(folder)), st.st_size,
                     st.st_mtime_ns if st.st_size else 0))
    return out


def _move_in(folder: Path, path: Path) -> None:
    """Rename ``folder`` to ``path``; a ``path`` there is renamed aside first, then deleted
    (a kill in between leaves ``path`` absent, never a mixture)."""
    if path.exists():
        old = path.with_name(f".{path.name}.{os.getpid()}-{secrets.token_hex(4)}.old")
        os.replace(path, old)
        os.replace(folder, path)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(folder, path)


def moved(paths, work: str | os.PathLike, out: str | os.PathLike):
    """``paths`` (a path, or a dict or list of them) written under ``work``, as they are
    named once ``work`` has become ``out``."""
    if isinstance(paths, dict):
        return {k: moved(v, work, out) for k, v in paths.items()}
    if isinstance(paths, list | tuple):
        return type(paths)(moved(v, work, out) for v in paths)
    return Path(out) / Path(paths).relative_to(work)


def holds(*names: str):
    """A ``replaceable`` test: the folder holds one of ``names`` (earlier outputs)."""
    return lambda folder: any((Path(folder) / n).exists() for n in names)


def check_dir(path: str | os.PathLike, *, replaceable=lambda folder: False) -> None:
    """Raise :class:`OutputError` (or ``OSError``) now if :func:`atomic_dir` could not
    write ``path`` later: it is a file, lies under a file, is unwritable, or holds
    something that ``replaceable`` does not accept. Creates ``path``'s parent folders."""
    shutil.rmtree(_prepare_dir(Path(path), replaceable))


def _prepare_dir(path: Path, replaceable) -> Path:
    """Check ``path`` and create the temporary folder that will become it."""
    _check_target(path, replaceable)
    path.parent.mkdir(parents=True, exist_ok=True)
    _remove_abandoned(path)
    while True:
        tmp = _temporary_name(path)
        try:
            tmp.mkdir()  # 0777 less the umask
        except FileExistsError:  # pragma: no cover - 32 random bits collided
            continue
        return tmp


def _check_target(path: Path, replaceable) -> None:
    """:class:`OutputError` if ``path`` is not a folder missionsim may (re)place."""
    if path.exists() and not path.is_dir():
        raise OutputError(f"{path}: exists and is not a folder")
    if path.is_dir() and any(path.iterdir()) and not replaceable(path):
        raise OutputError(f"{path}: folder is not empty and holds no earlier outputs of this "
                          "command; choose a new or empty folder")
    for parent in path.parents:
        if parent.exists() and not parent.is_dir():
            raise OutputError(f"{path}: {parent} is not a folder")


def _remove_abandoned(path: Path) -> None:
    """Delete the ``.NAME.<pid>-*.tmp|.old`` folders of processes that no longer run."""
    for entry in path.parent.glob(f".{glob.escape(path.name)}.*-*"):
        pid = entry.name[len(path.name) + 2:].split("-", 1)[0]
        if entry.is_dir() and entry.suffix in (".tmp", ".old") and pid.isdigit() \
                and not _alive(int(pid)):
            shutil.rmtree(entry, ignore_errors=True)


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):  # someone else's process, or not POSIX: keep it
        return True
    return True


def write_text(path: str | os.PathLike, text: str) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def jsonable(obj):
    """``obj`` with NumPy scalars/arrays as Python values and NaN/inf as ``None``.

    Recurses into dicts, lists and tuples, so the result serialises as strict JSON.
    """
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if obj is None or isinstance(obj, bool | int | str):
        return obj
    return jsonable(_json_default(obj))


def dumps(obj, **kwargs) -> str:
    """Strict JSON text of ``obj`` (see :func:`jsonable`); never a bare NaN."""
    return json.dumps(jsonable(obj), allow_nan=False, **kwargs)


def write_json(path: str | os.PathLike, obj) -> Path:
    return write_text(path, dumps(obj, indent=2, sort_keys=True) + "\n")


def write_parquet(path: str | os.PathLike, frame: pd.DataFrame,
                  metadata: dict[str, str] | None = None) -> Path:
    """Write ``frame``; ``metadata`` (text keys and values) joins the file's key-value
    metadata beside pandas' own (``pyarrow.parquet.read_schema(path).metadata``)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(frame, preserve_index=False)
    if metadata:
        meta = dict(table.schema.metadata or {})
        meta.update({str(k).encode(): str(v).encode() for k, v in metadata.items()})
        table = table.replace_schema_metadata(meta)
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)
    return Path(path)


def write_csv(path: str | os.PathLike, frame: pd.DataFrame) -> Path:
    with atomic_path(path) as tmp:
        frame.to_csv(tmp, index=False)
    return Path(path)


def write_tables(stem: str | os.PathLike, frame: pd.DataFrame,
                 formats: tuple[str, ...] = ("csv",)) -> list[Path]:
    """Write ``frame`` as ``STEM.parquet`` and/or ``STEM.csv`` (``formats``, in order)."""
    written = []
    for kind in formats:
        path = Path(f"{stem}.{kind}")
        written.append(write_table(path, frame))
    return written


def write_table(path: str | os.PathLike, frame: pd.DataFrame) -> Path:
    """Write by suffix: ``.parquet`` or ``.csv``."""
    suffix = Path(path).suffix.lower()
    if suffix == ".parquet":
        return write_parquet(path, frame)
    if suffix == ".csv":
        return write_csv(path, frame)
    raise ValueError(f"{path}: unknown table format {suffix!r} (use .parquet or .csv)")


def _json_default(obj):
    import numpy as np
    import pandas as pd

    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    if obj is pd.NA or obj is pd.NaT:
        return None
    raise TypeError(f"cannot serialise {type(obj).__name__} to JSON")


def write_png(path: str | os.PathLike, fig, dpi: int = 110) -> Path:
    """Save a matplotlib figure as PNG atomically, then close it."""
    import matplotlib.pyplot as plt

    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
    plt.close(fig)
    return Path(path)
