"""One place that decides how the numeric core is compiled, once per process.

The physics functions are written in plain scalar Python so that numba can compile
them to machine code. ``kernel(fn)`` gives, in this order of choice:

1. ``NUMBA_DISABLE_JIT=1``: ``fn`` itself, run as ordinary Python (slow, but
   steppable in a debugger); the tests use that to check that both paths agree.
2. AOT: the ahead-of-time compiled export of ``fn`` from the extension module that
   ``python -m sitl.aot build`` (or ``pip install``) made from exactly these sources:
   ``sitl/_aot/k_<digest>.*.so``, the digest a hash of every sitl source (so a
   stale build is never loaded). numba is not imported at all in this mode: the
   process saves its ~120 MB (numba's import and its target context). A kernel the
   module has no export for (one added since, or never called by the build's
   workload) runs as plain Python, with a debug log (logger ``sitl.compile.jit``).
   ``SITL_AOT=0`` skips this mode; ``SITL_AOT_DIR`` names another directory to look
   for the module in (the tests build one in a temporary directory).
   ``SITL_AOT_CHECK=1`` checks every call of an export against the types it was
   compiled for (from the module's JSON manifest) and raises TypeError on a
   mismatch: the export's own conversion checks only an array's item size, so an
   int64 array or one of another rank would be misread; and it counts the calls
   of kernels that run as plain Python (``PLAIN_CALLS``). Slow; for the tests.
   Unlike the JIT's, an export holds the GIL while it runs (pycc's wrapper does
   not release it) and boxes each array it returns ~0.3 us slower; its scalar
   calls are ~0.1 us faster, and its machine code, for a generic CPU of the
   architecture, computes the same bits in the same time (sitl.compile.build).
3. JIT: ``numba.njit`` with the disk cache. numba checks a cached kernel only
   against its own file, not against the kernels it inlined from other files, so
   the cache lives in a directory named by a hash of all of sitl's sources and
   numba's version: any edit starts a fresh cache.
"""

import hashlib
import importlib.machinery
import importlib.util
import json
import logging
import os
from collections.abc import Callable
from importlib import metadata
from pathlib import Path
from types import ModuleType
from typing import Any, TypeVar

import numpy

F = TypeVar("F", bound=Callable[..., Any])

_PACKAGE_DIR = Path(__file__).parent.parent  # sitl/: the sources hashed, and _aot
AOT_DIR = _PACKAGE_DIR / "_aot"  # where the build puts the module (generated, gitignored)
AOT_PREFIX = "k_"  # the module is named k_<digest>
BUILD_FAILED_MARKER = "BUILD-FAILED.txt"  # setup.py leaves it in AOT_DIR when the build failed
MODE_PYTHON = "python"
MODE_AOT = "aot"
MODE_JIT = "jit"
# njit options of every kernel (the AOT build compiles with the same ones)
JIT_OPTIONS: dict[str, Any] = {
    "cache": True,
    "nogil": True,
    "fastmath": False,
    "error_model": "numpy",
}

log = logging.getLogger(__name__)

# Every kernel of the process by export name: the Python function (what the AOT
# build compiles and what a missing export falls back to).
KERNELS: dict[str, Callable[..., Any]] = {}
# In JIT mode, every kernel's numba dispatcher by export name (what the build reads).
DISPATCHERS: dict[str, Any] = {}
# Export names that run as plain Python in AOT mode (no export in the module).
MISSING_EXPORTS: list[str] = []
# In check mode (SITL_AOT_CHECK=1): how often each of those was called.
PLAIN_CALLS: dict[str, int] = {}


def source_digest() -> str:
    """A short hash of every sitl source (path and text) and numpy's major version.

    (numpy's major version: a module built against numpy 2's ABI is not loaded by 1.)
    """
    digest = hashlib.sha256(f"numpy {numpy.__version__.split('.')[0]}\0".encode())
    for path in sorted(_PACKAGE_DIR.rglob("*.py")):
        relative = path.relative_to(_PACKAGE_DIR).as_posix()
        digest.update(relative.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def aot_module_name(digest: str | None = None) -> str:
    """The extension module's name for sources with ``digest`` (default: these)."""
    return AOT_PREFIX + (digest or source_digest())


def export_name(function: Callable[..., Any]) -> str:
    """A kernel's export name, module-qualified: sitl.frames.wrap_pi -> sitl__frames__wrap_pi."""
    return f"{function.__module__}.{function.__qualname__}".replace(".", "__")


def _numba_version() -> str:
    """The installed version of numba, read without importing it."""
    try:
        return metadata.version("numba")
    except metadata.PackageNotFoundError:
        return "unknown"


def _cache_dir() -> Path:
    """Where JIT-compiled kernels are kept: $XDG_CACHE_HOME/sitl-bridge/numba-<hash>."""
    digest = hashlib.sha256(f"{_numba_version()} {source_digest()}".encode()).hexdigest()[:16]
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "sitl-bridge" / f"numba-{digest}"


def find_aot_module(directory: Path, name: str) -> Path | None:
    """The extension file of module ``name`` in ``directory`` for this Python, if any."""
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        candidate = directory / (name + suffix)
        if candidate.is_file():
            return candidate
    return None


def _load_aot() -> ModuleType | None:
    """The AOT module built from these sources, or None (not built, stale, unloadable)."""
    if os.environ.get("SITL_AOT", "1").strip().lower() in ("0", "off", "no", "false"):
        return None
    directory = Path(os.environ.get("SITL_AOT_DIR") or AOT_DIR)
    name = aot_module_name()
    path = find_aot_module(directory, name)
    if path is None:
        log.debug("no AOT module %s in %s: numba JIT", name, directory)
        return None
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        return None
    try:
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    except Exception as error:  # ImportError, or a module init that fails: never fatal
        log.warning("the AOT module %s does not load (%s): numba JIT", path, error)
        return None
    return module


def _matches(spec: str, value: object) -> bool:
    """Whether ``value`` is what an export's argument of ``spec`` was compiled for."""
    if spec == "float":
        return isinstance(value, float | numpy.float64)
    if spec == "int":
        return isinstance(value, int | numpy.integer) and not isinstance(value, bool)
    if spec == "bool":
        return isinstance(value, bool | numpy.bool_)
    if spec == "tuple":
        return isinstance(value, tuple)
    if spec.startswith("array:"):
        _, dtype, ndim = spec.split(":")
        return (
            isinstance(value, numpy.ndarray)
            and value.dtype.name == dtype
            and value.ndim == int(ndim)
        )
    return True  # a type the check does not know: not checked


def _checked(name: str, compiled: Callable[..., Any], specs: list[str]) -> Callable[..., Any]:
    """``compiled`` behind a check of its arguments' types (SITL_AOT_CHECK=1)."""

    def call(*arguments: object) -> Any:
        if len(arguments) != len(specs):
            raise TypeError(f"{name}: {len(arguments)} arguments, compiled for {len(specs)}")
        for position, (spec, value) in enumerate(zip(specs, arguments, strict=True)):
            if not _matches(spec, value):
                got = getattr(value, "dtype", None) or type(value).__name__
                shape = f", ndim {value.ndim}" if isinstance(value, numpy.ndarray) else ""
                raise TypeError(f"{name}: argument {position} is {got}{shape}, compiled for {spec}")
        return compiled(*arguments)

    return call


def _counted(name: str, function: Callable[..., Any]) -> Callable[..., Any]:
    """``function`` counting its calls in PLAIN_CALLS (SITL_AOT_CHECK=1)."""

    def call(*arguments: object, **keywords: object) -> Any:
        PLAIN_CALLS[name] = PLAIN_CALLS.get(name, 0) + 1
        return function(*arguments, **keywords)

    return call


def _manifest(module: ModuleType) -> dict[str, Any]:
    """The JSON manifest next to the AOT module (sitl.compile.build.manifest)."""
    path = Path(module.__file__ or "")
    sidecar = path.with_name(path.name.split(".")[0] + ".json")
    return json.loads(sidecar.read_text()) if sidecar.is_file() else {"exports": {}}


def _decide() -> tuple[str, ModuleType | None]:
    """(mode, AOT module or None) for this process."""
    if os.environ.get("NUMBA_DISABLE_JIT", "0").strip() not in ("", "0"):
        return MODE_PYTHON, None
    module = _load_aot()
    if module is not None:
        return MODE_AOT, module
    return MODE_JIT, None


MODE, AOT_MODULE = _decide()
CHECK_TYPES = MODE == MODE_AOT and os.environ.get("SITL_AOT_CHECK", "0").strip() not in ("", "0")
_SPECS: dict[str, list[str]] = _manifest(AOT_MODULE)["exports"] if CHECK_TYPES else {}  # type: ignore[arg-type]

if MODE == MODE_JIT:
    import numba

    if not os.environ.get("NUMBA_CACHE_DIR"):
        # (numba.config makes its options at import, from the environment: unseen by mypy)
        numba.config.CACHE_DIR = str(_cache_dir())  # type: ignore[attr-defined]


def kernel(function: F) -> F:
    """``function`` compiled as a GIL-free kernel (no Python objects inside); see the module."""
    name = export_name(function)
    KERNELS[name] = function
    if MODE == MODE_AOT:
        compiled = getattr(AOT_MODULE, name, None)
        if compiled is None:
            MISSING_EXPORTS.append(name)
            log.debug("no AOT export for %s: it runs as plain Python", name)
            return _counted(name, function) if CHECK_TYPES else function  # type: ignore[return-value]
        if CHECK_TYPES and name in _SPECS:
            return _checked(name, compiled, _SPECS[name])  # type: ignore[return-value]
        return compiled  # type: ignore[no-any-return]
    if MODE == MODE_PYTHON:
        return function
    dispatcher = numba.njit(**JIT_OPTIONS)(function)
    DISPATCHERS[name] = dispatcher
    return dispatcher  # type: ignore[no-any-return]


def describe() -> str:
    """One line: how this process runs its kernels."""
    if MODE == MODE_AOT:
        missing = f", {len(MISSING_EXPORTS)} as plain Python" if MISSING_EXPORTS else ""
        return f"kernels: AOT module {AOT_MODULE.__file__}{missing}"  # type: ignore[union-attr]
    if MODE == MODE_JIT:
        failed = AOT_DIR / BUILD_FAILED_MARKER
        why = f" ({failed.read_text().strip()})" if failed.is_file() else ""
        return f"kernels: numba JIT, cache {numba.config.CACHE_DIR}{why}"  # type: ignore[attr-defined]
    return "kernels: plain Python (NUMBA_DISABLE_JIT=1)"
