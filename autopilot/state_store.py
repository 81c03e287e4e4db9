"""Atomic JSON persistence in one state directory.

Each record is one JSON file ``<dir>/<name>.json``. A save writes a temporary file in the same
directory, fsyncs it, renames it over the old file with ``os.replace`` (atomic on POSIX) and fsyncs
the directory, so a crash leaves either the old or the new record, never a torn one.

A record that cannot be read (truncated, not JSON, not an object) is never overwritten: ``load``
moves it aside to ``<name>.corrupt-<n>.json`` and reports it, so the stored values stay on disk
for inspection while the caller starts from its defaults.

The parameter store uses record ``"parameters"``; the autopilot service reuses the same class for
the learned gain and the learning data.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

_NAME_CHARS = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-")


class StateStoreError(Exception):
    """A record could not be written (the previous record is left untouched)."""


@dataclass(frozen=True)
class LoadResult:
    """Outcome of :meth:`StateStore.load`.

    ``data`` is None when the record does not exist or is unreadable; ``error`` then says why
    (empty when the record simply does not exist yet); ``moved_to`` names the file a corrupt
    record was moved to.
    """

    data: dict | None
    error: str = ""
    moved_to: Path | None = None


class StateStore:
    """Small atomic JSON store rooted at ``directory`` (created on first save)."""

    def __init__(self, directory: str | os.PathLike[str]):
        self.directory = Path(directory)

    def path(self, name: str) -> Path:
        """File path of record ``name`` (letters, digits, ``_`` and ``-`` only)."""
        if not name or not set(name) <= _NAME_CHARS:
            raise ValueError(f"invalid record name {name!r}")
        return self.directory / f"{name}.json"

    def load(self, name: str) -> LoadResult:
        """Read record ``name``; a corrupt file is moved aside, never deleted."""
        path = self.path(name)
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            return LoadResult(None)
        except OSError as exc:
            return LoadResult(None, f"cannot read {path}: {exc}")
        try:
            data = json.loads(text)
            if not isinstance(data, dict):
                raise ValueError("top level is not an object")
        except ValueError as exc:
            moved = self._move_aside(path)
            where = f"; kept as {moved}" if moved else ""
            return LoadResult(None, f"corrupt record {path}: {exc}{where}", moved)
        return LoadResult(data)

    def save(self, name: str, data: dict) -> None:
        """Write record ``name`` atomically (temp file + fsync + os.replace + dir fsync)."""
        path = self.path(name)
        try:
            text = json.dumps(data, indent=1, sort_keys=True, allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise StateStoreError(f"record {name!r} is not plain finite JSON: {exc}") from exc
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=self.directory)
            try:
                with os.fdopen(fd, "w", encoding="utf-8") as f:
                    f.write(text)
                    f.flush()
                    os.fsync(f.fileno())
                os.replace(tmp, path)
            except BaseException:
                Path(tmp).unlink(missing_ok=True)
                raise
            self._fsync_dir()
        except OSError as exc:
            raise StateStoreError(f"cannot write {path}: {exc}") from exc

    def _move_aside(self, path: Path) -> Path | None:
        for n in range(1, 1000):
            target = path.with_name(f"{path.stem}.corrupt-{n}.json")
            if not target.exists():
                try:
                    os.replace(path, target)
                except OSError:
                    return None
                return target
        return None

    def _fsync_dir(self) -> None:
        try:
            fd = os.open(self.directory, os.O_RDONLY)
        except OSError:
            return
        try:
            os.fsync(fd)
        except OSError:
            pass  # some filesystems refuse fsync on directories; the rename is still atomic
        finally:
            os.close(fd)

