"""Where the compiled kernels are cached, found without importing numba (see _compile).

The figure process uses it to tell, at the cost of a file search, whether a first run is
under way (and compiles the small kernels while the first process compiles the loop).
"""

import hashlib
import os
import warnings
from pathlib import Path


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
        return True
    except OSError:
        return False


def cache_dir() -> str:
    """numba's cache folder for this version of the package's source: named after a hash
    of every module, under ``$XDG_CACHE_HOME/pneumadrive`` (or a temporary folder, with a
    warning, where that cannot be written)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return os.environ["NUMBA_CACHE_DIR"]
    digest = hashlib.sha256()
    root = Path(__file__).parent
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    name = f"numba-{digest.hexdigest()[:16]}"
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "pneumadrive"
    if _writable(base / name):
        return str(base / name)
    import tempfile

    user = os.getuid() if hasattr(os, "getuid") else "user"
    fallback = Path(tempfile.gettempdir()) / f"pneumadrive-{user}"
    warnings.warn(f"{base} cannot be written: the compiled kernels are cached in {fallback} "
                  "instead (set XDG_CACHE_HOME or NUMBA_CACHE_DIR to choose)", stacklevel=2)
    return str(fallback / name)
