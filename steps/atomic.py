"""Atomic file writes: a killed or failed stage leaves nothing that a rerun would trust.

``with atomic_path(out) as tmp: write(tmp)`` hands the writer a temporary path beside ``out`` (same
folder, so the rename cannot cross file systems, and the same suffix, so libraries that pick a
format by extension still do), then fsyncs it and renames it over ``out``. On any exception the
temporary file is removed and ``out`` is left as it was.
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any


def temporary_name(path: Path) -> Path:
    """``dir/name.tmp<pid>.<suffix>``: unique per process, keeps the final suffix."""
    path = Path(path)
    return path.with_name(f"{path.stem}.tmp{os.getpid()}{path.suffix}")


def fsync_path(path: Path) -> None:
    """Flush ``path``'s data to disk (before it is renamed into place)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path: Path | str) -> Iterator[Path]:
    """Yield a temporary path; on success fsync it and rename it to ``path``; on error remove it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_name(path)
    try:
        yield tmp
        if not tmp.exists():
            raise FileNotFoundError(f"{path}: the writer produced no file at {tmp}")
        fsync_path(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text(path: Path | str, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def write_json(path: Path | str, value: Any, indent: int | None = 1) -> None:
    write_text(path, json.dumps(value, indent=indent))
