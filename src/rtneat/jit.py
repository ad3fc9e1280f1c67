"""The one decorator of the core, `jit` (numba's `njit`, cached on disk), and its switches.

numba is a required dependency. `RTNEAT_NO_JIT=1` makes `jit` the identity, so the same source
runs as plain Python with the same bits (for pdb and tracebacks into the algorithm);
`RTNEAT_DEBUG=1` turns bounds checks on. A function compiles on its first call, for the
argument types it gets, and numba's cache (`cache_dir`) keeps it for later processes.
"""

from __future__ import annotations

import functools
import inspect
import os
import types
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rtneat.compile_cache import cache_root, install, numba_module

_POSITIONAL = inspect.Parameter.POSITIONAL_OR_KEYWORD


def jit_enabled() -> bool:
    """False when `RTNEAT_NO_JIT=1`: the core then runs as plain Python, the same bits, slowly
    (for debugging with pdb and tracebacks into the algorithm)."""
    return os.environ.get("RTNEAT_NO_JIT", "") in ("", "0")


def debug_checks() -> bool:
    """`RTNEAT_DEBUG=1`: bounds checks on in compiled code, and every row is validated after
    every replacement (`evolution.core`). Off in normal runs."""
    return os.environ.get("RTNEAT_DEBUG", "") not in ("", "0")


def cache_dir() -> Path:
    """Where numba keeps the compiled core (`RTNEAT_CACHE_DIR` moves it): a folder per module,
    named by its code and the code it reaches (`compile_cache`), so an edit never loads a stale
    caller and an edit outside the compiled modules recompiles nothing."""
    return cache_root(debug_checks())


_CACHE_SET = False


def _use_cache_dir() -> None:
    global _CACHE_SET
    if _CACHE_SET:
        return
    _CACHE_SET = True
    numba = numba_module()

    if os.environ.get("NUMBA_CACHE_DIR"):
        return  # the user's choice: numba's own locator, by source file
    install(numba, debug_checks())


def jit(fn: Callable[..., Any] | None = None, *, inline: bool = False) -> Any:
    """The one decorator of the core: `numba.njit`, compiled on first use and cached on disk
    (`cache_dir`, so a machine compiles once), or `fn` itself when `RTNEAT_NO_JIT=1`.

    `inline=True` inlines a small function into its callers at numba's level: a call that
    passes NamedTuples of arrays costs a few hundred ns (every array is a dozen arguments), so
    per-gene and per-slot helpers are inlined.
    """
    if fn is None:
        return functools.partial(jit, inline=inline)
    if not jit_enabled():
        return fn
    numba = numba_module()
    _use_cache_dir()
    return numba.njit(
        cache=True,
        nogil=True,
        error_model="numpy",
        boundscheck=debug_checks(),
        inline="always" if inline else "never",
    )(fn)


def _overload_for(stub: Any, on: int, names: list[str], cls: type, impl: Any) -> None:
    """`impl` as numba's implementation of `stub` for arguments whose `on`-th is a `cls`: its
    own Python function, its parameters renamed to the stub's (numba matches an overload's
    names with its implementation's), compiled for its callers and linked into them (LLVM may
    inline it), not through an adapter of its own and one more library. (Inlined at numba's
    level, the small ones made numba warn of a variable out of scope.)"""
    from numba.extending import overload

    function = impl.py_func
    code = function.__code__
    if code.co_argcount != len(names) or set(names) & set(code.co_varnames[len(names) :]):
        raise TypeError(f"{function.__qualname__}: its parameters must be those of {stub.__name__}")
    renamed = types.FunctionType(
        code.replace(co_varnames=(*names, *code.co_varnames[len(names) :])),
        function.__globals__,
        function.__name__,
        function.__defaults__,
        function.__closure__,
    )

    def typing(*args: Any) -> Any:
        kind = STRUCT_CLASSES.get(type(args[on])) or getattr(args[on], "instance_class", None)
        return renamed if kind is cls else None

    typing.__signature__ = inspect.Signature(  # type: ignore[attr-defined]
        [inspect.Parameter(n, _POSITIONAL) for n in names]
    )
    overload(stub)(typing)


STRUCT_CLASSES: dict[type, type] = {}  # a struct's numba type class -> its class (`structs`)


def generic(on: int = 0) -> Callable[[Callable[..., Any]], Any]:
    """A core operation whose implementation is chosen by the type of argument `on` (a
    struct or a NamedTuple: a genome store, a core, a task), in compiled code (a numba overload, resolved
    at compile time) and in plain Python alike. Each kind registers its implementation with
    `@operation.register(TheNamedTuple)` over a `@jit` function of the same parameters; so a
    loop written once over the policy runs on every kind of genome and task."""

    def wrap(fn: Callable[..., Any]) -> Any:
        impls: dict[type, Any] = {}
        names = list(inspect.signature(fn).parameters)

        @functools.wraps(fn)
        def stub(*args: Any) -> Any:
            return impls[type(args[on])](*args)

        def register(cls: type) -> Callable[[Any], Any]:
            def add(impl: Any) -> Any:
                impls[cls] = impl
                if jit_enabled():
                    _overload_for(stub, on, names, cls, impl)
                return impl

            return add

        stub.register = register  # type: ignore[attr-defined]
        return stub

    return wrap


_TYPED_FLAGS = 0x1 | 0x2 | 0x100 | 0x400  # numpy's flag bits numba's array types depend on


def argument_kind(value: Any) -> Any:
    """What numba's type of `value` depends on, found in µs where `typeof` of a NamedTuple of a
    hundred arrays takes ms: an array's dtype, dimensions, layout and flags; a NamedTuple's
    class and its fields' kinds; any other value's Python type. Equal kinds give equal numba
    types (the converse may fail: a numpy and a Python float are told apart, at worst a
    needless re-typing)."""
    import numpy as np  # here: `import rtneat.jit` (the command line's start) stays without numpy

    if isinstance(value, np.ndarray):  # flags C and F contiguous, aligned, writeable (not OWNDATA)
        return (value.dtype, value.ndim, value.flags.num & _TYPED_FLAGS)
    if hasattr(value, "_numba_type_"):  # a struct: its type, kept beside it
        return value._numba_type_
    if isinstance(value, tuple) and hasattr(value, "_fields"):
        return (type(value), tuple(argument_kind(field) for field in value))
    return type(value)


class Compiled:
    """A compiled function called again and again with arguments of the same types (a driver's
    `Core`, its task): typed once, then called through its compiled entry point. Through the
    dispatcher numba re-derives the type of every argument on each call, milliseconds for a
    NamedTuple of a hundred arrays; the entry point only unboxes them (tens of µs).

    The entry point trusts its types: given others it reads memory wrongly or crashes. So each
    call checks its arguments against those it was typed with: the same objects pass at once
    (a NamedTuple and its arrays keep their types), others by `argument_kind`; a change of type
    goes through the dispatcher again and types the entry anew. `retype()` says so ahead (after
    the arguments' types may have changed)."""

    def __init__(self, fn: Callable[..., Any]) -> None:
        self.fn = fn
        self.entry: Callable[..., Any] | None = None
        self._args: tuple[Any, ...] = ()  # the arguments of the last call, and their kinds
        self._kinds: tuple[Any, ...] = ()

    def __call__(self, *args: Any) -> Any:
        if self.entry is not None and self._same_types(args):
            return self.entry(*args)
        self.entry = None
        result = self.fn(*args)  # compiles, or loads from the cache, and types the arguments
        overloads = getattr(self.fn, "overloads", None)
        if overloads is not None:
            signature = tuple(self.fn.typeof_pyval(a) for a in args)  # type: ignore[attr-defined]
            if signature in overloads:
                self.entry = overloads[signature].entry_point
                self._args, self._kinds = args, tuple(argument_kind(a) for a in args)
        return result

    def _same_types(self, args: tuple[Any, ...]) -> bool:
        if len(args) != len(self._args):
            return False
        for new, old, kind in zip(args, self._args, self._kinds, strict=True):
            if new is not old and argument_kind(new) != kind:
                return False
        self._args = args  # the next call with these objects passes at once
        return True

    def retype(self) -> None:
        self.entry = None
        self._args = self._kinds = ()
