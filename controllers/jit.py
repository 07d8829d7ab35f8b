"""Compiled model kernels: numba's ``njit`` with a per-user on-disk cache, or plain Python.

Every hot equation of the project (fuzzy basis functions, adaptive laws, plant
right-hand sides and their RK4 loops) is written once, as a function decorated with
:func:`kernel`. With numba importable the decorator compiles it (``nopython``, no
``fastmath``: IEEE semantics, so results do not depend on instruction reordering) and
caches the machine code on disk; without numba the very same function runs as Python
(slower, same equations), and :data:`REASON` says why.

Cache
-----
Compiled code is cached per user in ``$FUZZYCOSIM_NUMBA_CACHE``, else
``$XDG_CACHE_HOME/fuzzycosim/numba``, else ``~/.cache/fuzzycosim/numba`` (the first one
that is writable; with none, kernels are compiled in memory in every process). Entries
are keyed by the module name and the *content* of the kernel's source file and of the
files of the kernels it calls, not by their path or modification time: an FMU extracted
to a new temporary folder in every run (its vendored copy of this code has the same content
each time) finds the code compiled in an earlier run, and a changed equation is never
served stale code from an unchanged caller. The module name cannot be left out of the key:
numba's cached code finds its globals by importing its module by name. An FMU's vendored
package is therefore named after the content of its code alone
(``fmus.builder.code_digest``), so two checkouts of one source version, each with its own
virtual environment, share the entries.

``FUZZYCOSIM_NO_JIT=1`` in the environment disables compilation (the pure-Python path),
e.g. to check that both paths agree.
"""

from __future__ import annotations

import hashlib
import logging
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

__all__ = ["ENABLED", "REASON", "CACHE_DIR", "kernel", "kernels", "status", "uncached"]

logger = logging.getLogger(__name__)

F = TypeVar("F", bound=Callable[..., Any])

#: every kernel defined so far (the compiled dispatcher, or the plain function)
_KERNELS: list[Any] = []


def _writable_cache_dir() -> Path | None:
    """The first writable candidate cache folder (created if needed), or None."""
    candidates: list[Path] = []
    env = os.environ.get("FUZZYCOSIM_NUMBA_CACHE")
    if env:
        candidates.append(Path(env))
    xdg = os.environ.get("XDG_CACHE_HOME")
    if xdg and os.path.isabs(xdg):
        candidates.append(Path(xdg) / "fuzzycosim" / "numba")
    try:
        candidates.append(Path.home() / ".cache" / "fuzzycosim" / "numba")
    except (RuntimeError, KeyError, OSError):  # no home directory for this user
        pass
    for path in candidates:
        try:
            path.mkdir(parents=True, exist_ok=True)
            probe = path / f".probe-{os.getpid()}"
            probe.write_bytes(b"")
            probe.unlink()
        except OSError:
            continue
        return path
    return None


def _load_numba() -> tuple[Any, str]:
    if os.environ.get("FUZZYCOSIM_NO_JIT", "").strip() not in ("", "0"):
        return None, "FUZZYCOSIM_NO_JIT is set"
    try:
        import numba
    except Exception as exc:  # noqa: BLE001 - any import failure means: run as Python
        return None, f"numba cannot be imported ({type(exc).__name__}: {exc})"
    return numba, ""


_numba, REASON = _load_numba()
#: True when kernels are compiled with numba; False: they run as plain Python
ENABLED: bool = _numba is not None
#: the on-disk cache folder of the compiled kernels (None: compiled in memory only)
CACHE_DIR: Path | None = _writable_cache_dir() if ENABLED else None


def _kernel_dependencies(py_func: Callable[..., Any], seen: set[int]) -> list[str]:
    """Source files of ``py_func`` and of the kernels it calls (transitively), sorted."""
    files = {os.path.abspath(py_func.__code__.co_filename)}
    names: set[str] = set()
    todo = [py_func.__code__]
    while todo:
        code = todo.pop()
        names.update(code.co_names)
        todo.extend(c for c in code.co_consts if hasattr(c, "co_names"))
    for name in names:
        obj = py_func.__globals__.get(name)
        inner = getattr(obj, "py_func", None)
        if inner is not None and id(inner) not in seen:
            seen.add(id(inner))
            files.update(_kernel_dependencies(inner, seen))
    return sorted(files)


def _content_stamp(py_func: Callable[..., Any]) -> str:
    # the module name is part of the key: compiled code refers to its module by name (a
    # vendored copy of a file, under another package name, gets entries of its own)
    h = hashlib.sha256(f"{py_func.__module__}\0".encode())
    for f in _kernel_dependencies(py_func, {id(py_func)}):
        try:
            h.update(Path(f).read_bytes())
        except OSError:
            h.update(f.encode())
        h.update(b"\0")
    return h.hexdigest()


def _install_locator() -> bool:
    """Put a content-keyed cache locator first in numba's list (for kernels only)."""
    try:
        from numba.core import caching
    except Exception:  # noqa: BLE001
        return False

    class ContentCacheLocator(caching._CacheLocator):
        """Cache entries of a kernel under a hash of its sources, wherever they live."""

        def __init__(self, py_func: Callable[..., Any], py_file: str) -> None:
            self._lineno = py_func.__code__.co_firstlineno
            self._stamp = _content_stamp(py_func)
            stem = Path(py_file).stem
            self._cache_path = str(CACHE_DIR / f"{stem}-{self._stamp[:24]}")

        def get_cache_path(self) -> str:
            return self._cache_path

        def get_source_stamp(self) -> str:
            return self._stamp

        def get_disambiguator(self) -> str:
            return str(self._lineno)

        @classmethod
        def from_function(cls, py_func: Callable[..., Any], py_file: str) -> Any:
            if CACHE_DIR is None or not getattr(py_func, "_fuzzycosim_kernel", False):
                return None
            if not os.path.exists(py_file):
                return None
            self = cls(py_func, py_file)
            try:
                self.ensure_cache_path()
            except OSError:
                return None
            return self

    try:
        classes = caching.CacheImpl._locator_classes
        if not any(c.__name__ == "ContentCacheLocator" for c in classes):
            classes.insert(0, ContentCacheLocator)
    except AttributeError:
        return False
    return True


_CACHING = ENABLED and CACHE_DIR is not None and _install_locator()


def kernel(fn: F) -> F:
    """Compile ``fn`` with numba (nopython, cached, IEEE arithmetic) or return it unchanged.

    The compiled dispatcher keeps the Python function as ``.py_func`` (the same
    equations, interpreted), which is what runs when numba is missing.

    Parameters
    ----------
    fn : callable
        A function numba can compile in nopython mode (numbers and numpy arrays in,
        numbers, arrays or tuples of them out).

    Returns
    -------
    callable
        The dispatcher, or ``fn`` itself.
    """
    if not ENABLED:
        fn.py_func = fn  # type: ignore[attr-defined]
        _KERNELS.append(fn)
        return fn
    fn._fuzzycosim_kernel = True  # type: ignore[attr-defined]
    compiled = _numba.njit(cache=_CACHING, error_model="numpy", nogil=True)(fn)
    _KERNELS.append(compiled)
    return compiled  # type: ignore[no-any-return]


def kernels() -> list[Any]:
    """Every kernel defined so far (dispatchers, or plain functions without numba)."""
    return list(_KERNELS)


def uncached() -> int:
    """How many of the kernels defined so far have no machine code in the on-disk cache yet.

    Those are compiled on their first call (seconds each); 0 without numba or without a cache.
    """
    if not _CACHING:
        return 0
    count = 0
    for k in _KERNELS:
        index = getattr(getattr(getattr(k, "_cache", None), "_cache_file", None), "_index_path", None)
        if index is not None and not os.path.exists(index):
            count += 1
    return count


def status() -> str:
    """One line: compiled (with the cache folder) or pure Python (and why)."""
    if not ENABLED:
        return f"model kernels run as pure Python (slower): {REASON}"
    where = str(CACHE_DIR) if _CACHING else "in memory only (no writable cache folder)"
    return f"model kernels compiled by numba {_numba.__version__}, cache {where}"

