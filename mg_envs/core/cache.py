"""Generated datasets cached in the user's cache folder, keyed by what generated them.

`cached_arrays(name, key, build)` returns the arrays `build()` makes, from
`<cache folder>/<name>-<hash of key>.npz` when that file is there and its SHA-256 checksum
matches the one recorded beside it (`.json`, with the key itself); otherwise it builds them,
writes both files (atomically: a half-written file is never read) and returns them. The key
holds everything the data depend on (sizes, seed, and a version of the generator: the hash
of its source), so a changed generator writes a new file instead of reading a stale one.

The cache folder is `$MG_CACHE_DIR` when set, else the platform's user cache folder for `mg`
(`platformdirs.user_cache_dir`, e.g. `~/.cache/mg` on Linux).
"""

from __future__ import annotations

import hashlib
import inspect
import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import numpy as np
import platformdirs


def cache_dir() -> Path:
    return Path(os.environ.get("MG_CACHE_DIR") or platformdirs.user_cache_dir("mg"))


def source_version(*modules: ModuleType) -> str:
    """A hash of the modules' source code: the generator's version."""
    digest = hashlib.sha256()
    for module in modules:
        digest.update(inspect.getsource(module).encode())
    return digest.hexdigest()[:16]


def _file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as file:
        for block in iter(lambda: file.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def cache_path(name: str, key: dict) -> Path:
    key_hash = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]
    return cache_dir() / f"{name}-{key_hash}.npz"


def _atomic_write(path: Path, write: Callable[[Path], None]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, suffix=path.suffix)
    os.close(handle)
    try:
        write(Path(temporary))
        os.replace(temporary, path)
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)


def load_cached(name: str, key: dict) -> dict[str, np.ndarray] | None:
    """The cached arrays for `key`, or None when absent, unrecorded or failing the checksum."""
    path = cache_path(name, key)
    record = path.with_suffix(".json")
    if not (path.exists() and record.exists()):
        return None
    try:
        recorded = json.loads(record.read_text())
    except json.JSONDecodeError:
        return None
    if recorded.get("key") != key or recorded.get("sha256") != _file_sha256(path):
        return None
    with np.load(path) as data:
        return {name: data[name] for name in data.files}


def cached_arrays(name: str, key: dict, build: Callable[[], dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """`build()`'s arrays, cached under `name` and `key` (module docstring)."""
    found = load_cached(name, key)
    if found is not None:
        return found
    arrays = build()
    path = cache_path(name, key)
    _atomic_write(path, lambda temporary: np.savez(temporary, **arrays))
    record = {"key": key, "sha256": _file_sha256(path)}
    _atomic_write(path.with_suffix(".json"), lambda temporary: temporary.write_text(json.dumps(record, indent=1)))
    return arrays
