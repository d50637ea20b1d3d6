"""Where numba caches compiled kernels.

Numba's on-disk cache is invalidated only when the file that holds the cached function changes,
not when a function it calls (in another module) changes. To never run a stale kernel we point
numba at a cache folder keyed by a hash of every source file of this package that holds
kernels. This module must be imported before any kernel module, which ``vertex_env/__init__.py``
does. A user-set
``NUMBA_CACHE_DIR`` is respected as it is.
"""
import hashlib
import os
from pathlib import Path


def _source_hash(package_dir: Path) -> str:
    digest = hashlib.sha1()
    for path in sorted(package_dir.rglob("*.py")):
        text = path.read_bytes()
        # only kernel files matter, and the effect registry (compose.py's kernels are
        # generated from it)
        registry = path.relative_to(package_dir).as_posix() == "effects/__init__.py"
        if b"njit" not in text and b"_jit import" not in text and not registry:
            continue
        digest.update(str(path.relative_to(package_dir)).encode())
        digest.update(text)
    import numba

    digest.update(numba.__version__.encode())
    return digest.hexdigest()[:16]


def configure() -> str:
    """Set numba's cache folder (unless the user chose one) and return it."""
    import numba

    if os.environ.get("NUMBA_CACHE_DIR"):
        return os.environ["NUMBA_CACHE_DIR"]
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "vertex_env"
    folder = base / f"numba-{_source_hash(Path(__file__).parent)}"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return ""
    numba.config.CACHE_DIR = str(folder)
    return str(folder)
