"""Writing a small file so that a reader, or the same program after a crash, finds the old
version or the new one whole, never a mix."""

from __future__ import annotations

import os
import secrets
from pathlib import Path

__all__ = ["write_atomic"]


def write_atomic(path: Path, data: bytes, *, durable: bool, exclusive: bool = False, mode: int = 0o600) -> None:
    """Write ``data`` to a hidden temporary file beside ``path``, then move it into place.

    ``exclusive``: link instead of replace, so an existing file is never overwritten (raises
    FileExistsError). ``durable``: fsync the file and its folder, so the new version also
    survives a power cut (a killed process never loses it either way)."""
    tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, mode)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            if durable:
                f.flush()
                os.fsync(f.fileno())
        if exclusive:
            os.link(tmp, path)
        else:
            os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    if durable:
        dfd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
