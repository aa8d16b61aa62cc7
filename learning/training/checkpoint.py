"""Training checkpoints that survive a crash and are never loaded damaged.

A checkpoint is a small container: a magic line, the SHA-256 and length of its body, and
the body (an uncompressed ``.npz`` of named arrays). It is written atomically (temporary
file, fsync, rename, fsync of the folder), so after a crash at any moment the file on
disk is the previous checkpoint or the new one, whole. Reading checks the magic, the
length (a truncated file) and the digest (flipped bytes) before anything is parsed.
"""

from __future__ import annotations

import hashlib
import io
import struct
import zipfile
from pathlib import Path

import numpy as np

from transport.files import atomic_write_bytes
from transport.npz import npz_bytes

__all__ = ["CheckpointError", "write_checkpoint", "read_checkpoint", "encode_checkpoint", "decode_checkpoint", "MAGIC"]

MAGIC = b"SQKF-CHECKPOINT 1\n"
_HEAD = struct.Struct(">32sQ")  # digest, body length


class CheckpointError(ValueError):
    """A checkpoint that is missing, truncated, corrupt or not one of ours; it was not loaded."""


def encode_checkpoint(arrays: dict[str, np.ndarray]) -> bytes:
    """A checkpoint's bytes: what `write_checkpoint` writes, or a cluster's worker sends its driver."""
    body = npz_bytes(arrays)
    return MAGIC + _HEAD.pack(hashlib.sha256(body).digest(), len(body)) + body


def write_checkpoint(path: Path, arrays: dict[str, np.ndarray]) -> None:
    atomic_write_bytes(Path(path), encode_checkpoint(arrays))


def read_checkpoint(path: Path) -> dict[str, np.ndarray]:
    """The arrays of a whole, undamaged checkpoint; `CheckpointError` naming the damage otherwise."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise CheckpointError(f"{path}: cannot be read ({exc.strerror})") from None
    return decode_checkpoint(raw, str(path))


def decode_checkpoint(raw: bytes, where: str) -> dict[str, np.ndarray]:
    """The arrays of checkpoint bytes (``where`` names them in an error), checked before parsing."""
    if not raw.startswith(MAGIC):
        raise CheckpointError(f"{where}: not an sqkf checkpoint (no {MAGIC.strip().decode()!r} header)")
    head = raw[len(MAGIC): len(MAGIC) + _HEAD.size]
    if len(head) < _HEAD.size:
        raise CheckpointError(f"{where}: truncated inside its header ({len(raw)} bytes)")
    digest, length = _HEAD.unpack(head)
    body = raw[len(MAGIC) + _HEAD.size:]
    if len(body) != length:
        raise CheckpointError(f"{where}: truncated or padded: the body is {len(body)} bytes, its header says {length}")
    if hashlib.sha256(body).digest() != digest:
        raise CheckpointError(f"{where}: corrupt: the body's SHA-256 does not match its header")
    try:
        with np.load(io.BytesIO(body), allow_pickle=False) as data:
            return {name: data[name] for name in data.files}
    except (OSError, ValueError, zipfile.BadZipFile) as exc:  # a digest-correct body we cannot parse
        raise CheckpointError(f"{where}: unreadable arrays ({exc})") from None
