"""Where pneumadrive's compiled kernels are cached, found without importing numba.

numba's cache checks only the source file of the function it compiles, not the files of
the kernels it calls, so an edited callee could run stale. pneumadrive's kernels are
therefore cached in a folder named after a hash of the whole package's source: any
change to any kernel starts a fresh cache. Caches of other versions left unused for 30
days are removed. Only pneumadrive's kernels go there (:mod:`pneumadrive.jit.door`);
numba's own setting is never changed.

The folder is ``$PNEUMADRIVE_CACHE_DIR`` if set, else ``$NUMBA_CACHE_DIR`` if set (the
user's choice for numba's caches), else ``$XDG_CACHE_HOME/pneumadrive/numba-<hash>``.
"""

import hashlib
import os
import warnings
from functools import lru_cache
from pathlib import Path

#: the package's folder, whose source names the cache
_PACKAGE = Path(__file__).resolve().parent.parent


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
        return True
    except OSError:
        return False


def _prune(current: Path, max_age_days: float = 30.0) -> None:
    """Remove the caches of other source versions unused for ``max_age_days``."""
    import shutil
    import time

    if not current.parent.is_dir():
        return
    limit = time.time() - max_age_days * 86400.0
    for other in current.parent.glob("numba-*"):
        try:
            if other != current and other.is_dir() and other.stat().st_mtime < limit:
                shutil.rmtree(other, ignore_errors=True)
        except OSError:
            pass


def cache_dir() -> str:
    """The folder of pneumadrive's compiled kernels and generated modules."""
    for variable in ("PNEUMADRIVE_CACHE_DIR", "NUMBA_CACHE_DIR"):
        if os.environ.get(variable):
            return os.environ[variable]
    return _hashed_dir(os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache"))


@lru_cache(maxsize=1)
def _hashed_dir(home: str) -> str:
    """The folder for this version of the package's source: named after a hash of every
    module, under ``$XDG_CACHE_HOME/pneumadrive`` (or a temporary folder, with a warning,
    where that cannot be written); other versions' folders unused for 30 days pruned."""
    digest = hashlib.sha256()
    for path in sorted(_PACKAGE.rglob("*.py")):
        digest.update(path.relative_to(_PACKAGE).as_posix().encode())
        digest.update(path.read_bytes())
    name = f"numba-{digest.hexdigest()[:16]}"
    base = Path(home) / "pneumadrive"
    if _writable(base / name):
        _prune(base / name)
        return str(base / name)
    import tempfile

    user = os.getuid() if hasattr(os, "getuid") else "user"
    fallback = Path(tempfile.gettempdir()) / f"pneumadrive-{user}"
    warnings.warn(f"{base} cannot be written: the compiled kernels are cached in {fallback} "
                  "instead (set XDG_CACHE_HOME or PNEUMADRIVE_CACHE_DIR to choose)",
                  stacklevel=2)
    return str(fallback / name)
