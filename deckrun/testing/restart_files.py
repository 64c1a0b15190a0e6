"""Restart files altered on purpose, for the tests of what the reader refuses."""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np

from deckrun.io.restart import HEADER_KEY


def with_format_version(path, out, version: int) -> Path:
    """A copy of the restart file ``path`` at ``out`` whose header claims
    format ``version`` (every other member byte for byte); returns ``out``."""
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.infolist():
            blob = src.read(item)
            if item.filename == f"{HEADER_KEY}.npy":
                header = json.loads(np.load(io.BytesIO(blob)).tobytes())
                header["format_version"] = version
                buf = io.BytesIO()
                np.save(buf, np.frombuffer(json.dumps(header).encode(), np.uint8))
                blob = buf.getvalue()
            dst.writestr(item, blob)
    return Path(out)
