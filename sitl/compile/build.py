"""Build the AOT extension module: every kernel exported with the signatures it was called with.

Runs in a process whose kernels are numba JIT dispatchers (``SITL_AOT=0``) and
whose JIT cache is empty: numba.pycc links the IR of the kernels it calls, which a
kernel loaded from the disk cache does not have. The steps:

1. import every sitl module, so that every ``@kernel`` is registered (sitl.compile.jit.KERNELS);
2. run the workload (sitl.compile.workload) under the JIT: numba records each
   kernel's signatures (literal integers widened to int64);
3. one signature per kernel: the signatures of a kernel are unified position by
   position (int64 with float64 -> float64, C with A layout -> A); a kernel the
   workload never reached gets one from its type hints if they are all scalars
   (float, int, bool); a kernel with a function argument (sitl.model.integrators' euler
   and rk4) or arguments that do not unify gets no export (in AOT mode it runs
   as plain Python, which is only ever the case for calls from Python); array
   arguments are exported with any layout ("A"): pycc does not check strides;
4. each export is a one-line function that calls the kernel's dispatcher: the
   kernel compiles with its own options (sitl.compile.jit.JIT_OPTIONS: error_model numpy,
   no fastmath), so the machine code does what the JIT's does, for a generic CPU
   of the architecture (``SITL_AOT_CPU`` names another, e.g. "host"); kernels call
   kernels as under the JIT (inlined by LLVM), only Python's calls go through exports;
5. numba.pycc compiles and links ``k_<digest>`` into the output directory (staged
   in a temporary directory, then renamed: a half-written module is never loaded),
   with ``unpickle_once`` (returned arrays box ~0.3 us faster), and writes
   ``k_<digest>.json`` next to it (``manifest``: sitl.compile.jit's check mode reads it).

Measured here (numba 0.68.1, 2 shared cores): the build takes 20-85 s by the load,
most of it numba compiling the kernels for the workload; 68 of 70 kernels get an export.
"""

import contextlib
import importlib
import inspect
import json
import os
import pkgutil
import shutil
import tempfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import sitl
from sitl.compile import jit

SCALAR_HINTS = {"float": "float64", "int": "int64", "bool": "boolean"}
SKIPPED_PACKAGES = ("sitl.aot", "sitl.compile")  # the build itself: it defines no kernels


@dataclass(frozen=True)
class Export:
    """One kernel's export: its name in the module, the signature and where it came from."""

    name: str
    signature: Any  # numba.core.typing.Signature
    origin: str  # "workload" | "type hints"


@dataclass(frozen=True)
class Plan:
    """What the module will hold: the exports and, for each kernel left out, why."""

    exports: tuple[Export, ...]
    left_out: dict[str, str]


def import_all() -> tuple[list[str], dict[str, str]]:
    """Import every module of the sitl package, registering every kernel.

    Returns (the modules imported, {module: why not} for those that do not import
    here, e.g. one needing a package the build environment lacks: their kernels get
    no export and run as plain Python in AOT mode).
    """
    names, failed = [], {}
    for info in pkgutil.walk_packages(sitl.__path__, prefix="sitl.", onerror=lambda _: None):
        if info.name.startswith(SKIPPED_PACKAGES):
            continue
        try:
            importlib.import_module(info.name)
        except Exception as error:  # the build goes on without that module's kernels
            failed[info.name] = repr(error)
        else:
            names.append(info.name)
    return names, failed


def _unified_arguments(signatures: list[tuple[Any, ...]]) -> tuple[Any, ...] | None:
    """One argument tuple for all ``signatures`` (literals widened), None if they do not unify."""
    from numba.core import types
    from numba.core.registry import cpu_target

    typing_context = cpu_target.typing_context
    plain = {tuple(types.unliteral(t) for t in signature) for signature in signatures}
    if len({len(arguments) for arguments in plain}) != 1:
        return None
    unified = []
    for position in zip(*plain, strict=True):
        common = typing_context.unify_types(*position) if len(set(position)) > 1 else position[0]
        if common is None:
            return None
        unified.append(common)
    return tuple(unified)


def _from_hints(function: Callable[..., Any]) -> tuple[Any, ...] | None:
    """Argument types from ``function``'s type hints when all are float, int or bool."""
    from numba.core import types

    parameters = inspect.signature(function).parameters.values()
    arguments = []
    for parameter in parameters:
        hint = parameter.annotation
        name = hint if isinstance(hint, str) else getattr(hint, "__name__", None)
        if name not in SCALAR_HINTS or parameter.kind is not parameter.POSITIONAL_OR_KEYWORD:
            return None
        arguments.append(getattr(types, SCALAR_HINTS[name]))
    return tuple(arguments)


def _any_layout(arguments: tuple[Any, ...]) -> tuple[Any, ...]:
    """Array arguments of any layout ("A"): the export reads their strides.

    (pycc's argument conversion does not check an array's layout: an export compiled
    for "C" would read a strided view as if it were contiguous.)
    """
    from numba.core import types

    return tuple(t.copy(layout="A") if isinstance(t, types.Array) else t for t in arguments)


def _exportable(argument_types: tuple[Any, ...]) -> bool:
    """No function, dispatcher or Python-object arguments (pycc cannot unbox them)."""
    from numba.core import types

    allowed = (types.Number, types.Boolean, types.Array, types.BaseTuple)
    return all(isinstance(t, allowed) for t in argument_types)


def plan() -> Plan:
    """One export per kernel that can have one (see the module docstring, step 3)."""
    exports, left_out = [], {}
    for name, dispatcher in sorted(jit.DISPATCHERS.items()):
        seen = list(dispatcher.signatures)
        origin = "workload"
        arguments = _unified_arguments(seen) if seen else None
        if not seen:
            arguments, origin = _from_hints(jit.KERNELS[name]), "type hints"
        if arguments is None:
            left_out[name] = (
                "its signatures do not unify: " + "; ".join(map(str, seen))
                if seen
                else "the workload never called it and its type hints are not all scalars"
            )
            continue
        if not _exportable(arguments):
            left_out[name] = f"an argument pycc cannot take: {arguments}"
            continue
        arguments = _any_layout(arguments)
        try:
            dispatcher.compile(arguments)
        except Exception as error:  # e.g. hinted types the body does not accept
            left_out[name] = f"does not compile for {arguments}: {error}"
            continue
        signature = dispatcher.overloads[arguments].signature
        exports.append(Export(name, signature, origin))
    return Plan(tuple(exports), left_out)


def _wrapper(export: Export) -> Callable[..., Any]:
    """A function of the export's arity that calls the kernel's dispatcher (pycc compiles it)."""
    arguments = ", ".join(f"a{i}" for i in range(len(export.signature.args)))
    namespace: dict[str, Any] = {"target": jit.DISPATCHERS[export.name]}
    exec(f"def {export.name}({arguments}):\n    return target({arguments})\n", namespace)
    return namespace[export.name]  # type: ignore[no-any-return]


def target_cpu() -> str:
    """The CPU to compile for: "" (generic, any of the architecture) or ``SITL_AOT_CPU``.

    ``SITL_AOT_CPU=host`` names this machine's CPU: faster code another may not run.
    """
    name = os.environ.get("SITL_AOT_CPU", "").strip()
    if name == "host":
        import llvmlite.binding

        return str(llvmlite.binding.get_host_cpu_name())
    return name


def argument_spec(argument_type: Any) -> str:
    """An argument type as the check mode names it: float, int, bool, tuple, array:DTYPE:NDIM."""
    from numba.core import types

    if isinstance(argument_type, types.Array):
        return f"array:{argument_type.dtype}:{argument_type.ndim}"
    if isinstance(argument_type, types.Boolean):
        return "bool"
    if isinstance(argument_type, types.Integer):
        return "int"
    if isinstance(argument_type, types.Float):
        return "float"
    if isinstance(argument_type, types.BaseTuple):
        return "tuple"
    return str(argument_type)


def manifest(build: Plan, import_errors: dict[str, str]) -> dict[str, Any]:
    """The sidecar JSON: the argument specs of each export, why each kernel left out is."""
    import numba

    return {
        "numba": numba.__version__,
        "target_cpu": target_cpu() or "generic",
        "exports": {e.name: [argument_spec(t) for t in e.signature.args] for e in build.exports},
        "origins": {e.name: e.origin for e in build.exports},
        "left_out": build.left_out,
        "import_errors": import_errors,
    }


@contextlib.contextmanager
def unpickle_once() -> Iterator[None]:
    """While the module compiles: each deserialised object kept after its first use.

    numba's AOT boxing of a returned array unpickles the array's Python type
    (numpy.ndarray) at every call (pycc's numba_unpickle has no memo: ~0.3 us per
    array). Here each ``PythonAPI.unserialize`` site keeps its object in a module
    global once made and hands the caller a new reference each time, as before.
    """
    from numba.core import cgutils, pythonapi

    original: Callable[[Any, Any], Any] = pythonapi.PythonAPI.unserialize

    def unserialize_once(self: Any, structptr: Any) -> Any:
        cache = cgutils.add_global_variable(self.module, self.pyobj, "sitl_unpickled")
        cache.linkage = "internal"
        cache.initializer = self.pyobj(None)
        cached = self.builder.load(cache)
        with self.builder.if_then(cgutils.is_null(self.builder, cached), likely=False):
            self.builder.store(original(self, structptr), cache)
        value = self.builder.load(cache)
        self.incref(value)  # Py_IncRef: NULL (a failed unpickle) passes through
        return value

    # (a patch of numba's method for the compile, undone after it)
    pythonapi.PythonAPI.unserialize = unserialize_once  # type: ignore[method-assign]
    try:
        yield
    finally:
        pythonapi.PythonAPI.unserialize = original  # type: ignore[method-assign]


def compile_module(
    build: Plan, output_dir: Path, module_name: str, import_errors: dict[str, str] | None = None
) -> Path:
    """Compile the exports with numba.pycc into ``output_dir``; the module's path.

    Next to it, ``<module>.json`` (``manifest``): sitl.compile.jit's check mode reads it.
    """
    from numba.pycc import CC

    output_dir.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix="sitl-aot-", dir=output_dir))
    try:
        cc = CC(module_name, source_module=__name__)
        cc.output_dir = str(staging)
        cc.target_cpu = target_cpu()
        for export in build.exports:
            cc.export(export.name, export.signature)(_wrapper(export))
        with unpickle_once():
            cc.compile()
        sidecar = output_dir / f"{module_name}.json"
        sidecar.write_text(json.dumps(manifest(build, import_errors or {}), indent=1) + "\n")
        final: Path = output_dir / cc.output_file
        os.replace(staging / cc.output_file, final)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return final
