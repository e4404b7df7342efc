"""The code version that, with the resolved parameters, identifies a result."""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

import stz_core


@functools.cache
def code_version() -> str:
    """``stz_core.__version__`` plus a digest of the core's sources, so an
    edited core never serves results computed by an older one."""
    root = Path(stz_core.__file__).parent
    h = hashlib.sha256()
    for path in sorted(root.rglob("*")):
        if path.suffix in (".py", ".json") and "__pycache__" not in path.parts:
            h.update(path.relative_to(root).as_posix().encode())
            h.update(path.read_bytes())
    return f"{stz_core.__version__}+{h.hexdigest()[:12]}"
