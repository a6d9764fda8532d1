"""Keep numba's on-disk cache of the model in step with the model's sources.

numba re-compiles a cached function when *its own* file changes, not when a jitted
function it calls from another module does: after an edit of ``stick_slip.py``
the closed loop (``loop_kernel.py``) would go on running the old machine code.
So, before the kernels are imported, the sources of the model package are hashed;
when the hash differs from the one stamped beside the cache, the package's cache
files are dropped and numba compiles afresh (once).
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent
_CACHE = _PACKAGE / '__pycache__'
_STAMP = _CACHE / 'numba-sources.sha256'


def sources_digest() -> str:
    """SHA-256 over the model's Python sources and the shared P law (hex)."""
    digest = hashlib.sha256()
    files = sorted(_PACKAGE.glob('*.py'))
    try:
        import pneu_control.logic as logic   # compiled into the closed loop
        files.append(Path(logic.__file__).resolve())
    except ImportError:   # pragma: no cover - the package is always installed with us
        pass
    for path in files:
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def refresh() -> None:
    """Drop the model's numba cache files if the sources changed since they were written."""
    digest = sources_digest()
    try:
        if _STAMP.read_text() == digest:
            return
    except OSError:
        pass
    try:
        _CACHE.mkdir(exist_ok=True)
        for pattern in ('*.nbi', '*.nbc'):
            for path in _CACHE.glob(pattern):
                path.unlink(missing_ok=True)
        temporary = _STAMP.with_name(f'{_STAMP.name}.{os.getpid()}')
        temporary.write_text(digest)
        temporary.replace(_STAMP)   # atomic: concurrent importers see one stamp or the other
    except OSError:   # a read-only tree: numba then caches elsewhere or not at all
        pass
