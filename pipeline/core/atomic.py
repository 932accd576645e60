"""Atomic files: written to a hidden temp file in the same folder, then `os.replace`d into place.

A job killed by SIGKILL leaves its temp file `.<name>.partial-<random><suffix>`; the next write of the same path,
or the next `Stage` whose outputs include it, removes it (`remove_partials`)."""

from __future__ import annotations

import contextlib
import errno
import glob
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

_UMASK = os.umask(0)
os.umask(_UMASK)


PARTIAL_MARK = ".partial-"


def partial_files(path: str | os.PathLike) -> list[Path]:
    """The temp files `atomic_path` made for `path` that are still there (a writer was killed, or is writing)."""
    path = Path(path)
    if not path.parent.is_dir():
        return []
    return sorted(path.parent.glob(f".{glob.escape(path.name)}{PARTIAL_MARK}*"))


def remove_partials(path: str | os.PathLike) -> list[Path]:
    """Remove what killed writes of `path` left (`partial_files`); returns the removed paths.

    Safe because a path has one writer at a time: Snakemake runs one job per output and locks its outputs,
    and within a job the writes of one path follow each other. Temp files of other paths are never touched.
    """
    removed = []
    for stale in partial_files(path):
        with contextlib.suppress(FileNotFoundError):
            stale.unlink()
            removed.append(stale)
    return removed


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside `path`; on success it replaces `path`, on error it is removed.

    A job killed midway therefore leaves either the old file or none, never a partial one. SIGKILL gives no
    chance to remove the temp file (`.<name>.partial-<random><suffix>`, hidden, never a declared output):
    the next write of the same path removes it first, so a rerun leaves only final names.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        remove_partials(path)
        fd, tmp = tempfile.mkstemp(
            prefix=f".{path.name}{PARTIAL_MARK}", suffix=suffix or path.suffix or ".tmp", dir=path.parent
        )
    except OSError as err:
        raise write_error(path, err) from err
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        with open(tmp_path, "rb") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp_path, 0o666 & ~_UMASK)  # mkstemp makes 0600; artifacts are for everyone to read
        os.replace(tmp_path, path)
    except OSError as err:
        if is_write_failure(err):
            raise write_error(path, err) from err
        raise
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


#: errno values that mean "this folder cannot take the file" (full disk, quota, permissions, read-only mount).
_WRITE_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EACCES, errno.EPERM, errno.EROFS, errno.EFBIG}


def is_write_failure(err: OSError) -> bool:
    # pyarrow's own file writer raises a bare OSError whose text carries the strerror, not the errno
    return err.errno in _WRITE_ERRNOS or any(os.strerror(e) in str(err) for e in _WRITE_ERRNOS)


def write_error(path: Path, err: OSError) -> OSError:
    """The same OSError kind (errno kept), its message naming the final path and what to check."""
    hint = {errno.ENOSPC: "the disk is full", errno.EDQUOT: "the disk quota is exceeded"}.get(
        err.errno or 0, "is the results folder writable and is there free space?"
    )
    out = OSError(err.errno, f"cannot write {path}: {err.strerror or err} ({hint}); no partial file is left", str(path))
    return out if err.errno is not None else OSError(f"cannot write {path}: {err} ({hint}); no partial file is left")
