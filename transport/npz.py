"""NumPy archives whose bytes depend on their arrays alone.

``np.savez`` stamps every member with the time it was written, so the same tables saved twice
differ in a few bytes. An experiment's files are compared byte for byte across a local run, a
process pool and a Ray cluster (docs/cluster.md): these archives carry a fixed stamp, and
load with ``np.load`` as any other ``.npz``.
"""

from __future__ import annotations

import io
import zipfile
from typing import Mapping

import numpy as np

__all__ = ["npz_bytes"]

_STAMP = (1980, 1, 1, 0, 0, 0)  # the earliest a zip header can hold


def npz_bytes(arrays: Mapping[str, np.ndarray], compress: bool = False) -> bytes:
    """The ``.npz`` archive of ``arrays`` (no pickled objects), members in the mapping's order."""
    buf = io.BytesIO()
    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    with zipfile.ZipFile(buf, mode="w", compression=method) as archive:
        for name, value in arrays.items():
            member = zipfile.ZipInfo(f"{name}.npy", date_time=_STAMP)
            member.compress_type = method
            with archive.open(member, "w", force_zip64=True) as fh:  # zip64 as numpy writes it (gh-10776)
                np.lib.format.write_array(fh, np.asanyarray(value), allow_pickle=False)
    return buf.getvalue()
