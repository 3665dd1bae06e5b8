"""``njit`` for the graph's kernels: numba's on-disk cache, never stale across files.

numba's cache (``cache=True``) checks only the file that defines a kernel: a kernel that calls
a kernel of another file (``trt_control.conversions`` calls ``trt_sim.rotations.euler_into``,
the readers call ``trt_common.cdr_jit``) keeps the callee's old machine code after the callee's
file is edited, silently. Kernels made with :func:`njit` here are cached in the usual place
(``__pycache__`` beside the source) but stamped with a hash of every ``.py`` file of every
*registered* package, so an edit anywhere in them makes every cached kernel stale and each is
compiled again (about 30 s in all; ``scripts/setup`` does it once,
``python -m trt_bringup.warm``).

Registration: a package whose kernels use :func:`njit` installs a marker in the ament index,
resource type ``trt_jit_packages`` (its ``setup.py`` lists ``resource/<package>`` under
``share/ament_index/resource_index/trt_jit_packages``). The registry is read from the index, so
every process computes the same stamp, whatever it has imported; this package is always in it.

The stamp is numba's own mechanism (a cache locator's ``get_source_stamp``); the locator is
registered in front of numba's for these packages' files only.
"""

from __future__ import annotations

import hashlib
import importlib.util
import pathlib
from typing import TYPE_CHECKING, Any

import numba
from numba.core import caching

if TYPE_CHECKING:
    from collections.abc import Callable

RESOURCE_TYPE = 'trt_jit_packages'
_packages = None
_stamp = None
_files = None


def registered_packages() -> tuple:
    """Names of the packages whose files make the stamp (ament index ``trt_jit_packages``).

    Sorted; ``trt_common`` always. Without an ament index on ``AMENT_PREFIX_PATH`` (a bare
    ``python`` outside ``scripts/env.sh``) only ``trt_common``: the stamp then differs from
    the installed graph's, so kernels compile again rather than load stale code.
    """
    global _packages
    if _packages is None:
        names = {__package__}
        try:
            from ament_index_python.packages import get_resources

            names.update(get_resources(RESOURCE_TYPE))
        except (ImportError, LookupError, OSError):
            pass
        _packages = tuple(sorted(names))
    return _packages


def package_files() -> list:
    """The ``.py`` files (resolved paths, sorted) whose contents make the stamp."""
    global _files
    if _files is None:
        _files = _find_files()
    return _files


def _find_files() -> list:
    files = []
    for name in registered_packages():
        if name == __package__:
            dirs = [pathlib.Path(__file__).resolve().parent]
        else:
            spec = importlib.util.find_spec(name)
            locations = (spec.submodule_search_locations or []) if spec else []
            dirs = [pathlib.Path(d).resolve() for d in locations]
        for d in dirs:
            files.extend(p.resolve() for p in d.glob('*.py'))
    return sorted(set(files))


def sources_stamp(files: list | None = None) -> str:
    """SHA-1 (hex) of the names and contents of ``files`` (default :func:`package_files`)."""
    h = hashlib.sha1()
    for path in (package_files() if files is None else files):
        h.update(str(path.name).encode() + b'\0' + path.read_bytes() + b'\0')
    return h.hexdigest()


class PackageCacheLocator(caching.InTreeCacheLocator):
    """numba's in-tree cache for these packages' kernels, stamped with :func:`sources_stamp`."""

    @classmethod
    def from_function(cls, py_func: Callable, py_file: str) -> PackageCacheLocator | None:
        """This locator for a function defined in a registered package, else None."""
        if pathlib.Path(py_file).resolve() not in package_files():
            return None
        return super().from_function(py_func, py_file)

    def get_source_stamp(self) -> str:
        """The packages' stamp (numba compares it with the one saved beside the cache)."""
        global _stamp
        if _stamp is None:
            _stamp = sources_stamp()
        return _stamp


def _register() -> None:
    impl = getattr(caching, 'CacheImpl', None) or caching._CacheImpl     # numba >= 0.61 / older
    classes = impl._locator_classes
    if PackageCacheLocator not in classes:
        classes.insert(0, PackageCacheLocator)


def njit(*args: Any, **kwargs: Any) -> Callable:
    """``numba.njit(cache=True)`` with the :class:`PackageCacheLocator` (same arguments)."""
    _register()
    kwargs.setdefault('cache', True)
    return numba.njit(*args, **kwargs)
