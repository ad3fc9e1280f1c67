"""Named state for compiled code, passed by reference: `@struct` over a class of fields.

A NamedTuple of arrays reaches a compiled function as every one of its arrays, each a dozen
machine words and a reference count: a core of a hundred arrays made every call that was not
inlined cost hundreds of reference-count updates, and numba's compile time grew with the arrays
of every signature (numba/numba#5953, #6144). A `@struct` class is a numba structref: one
pointer, one reference count, its fields read by name in compiled code as in Python.

    @struct
    class Agents(Struct):
        fitness: np.ndarray
        age: np.ndarray

    agents = Agents(np.zeros(4), np.zeros(4, np.int64))   # positional or by name
    agents.fitness[0] = 1.0                               # the same memory as compiled code's
    wider = agents._replace(age=np.zeros(8, np.int64))    # a new struct, like a NamedTuple's

Fields are fixed once made, as a NamedTuple's are: compiled code changes the arrays they hold,
never which arrays they hold, so Python reads them from the values it was given (no compiled
getter on the way). With `RTNEAT_NO_JIT=1` a struct is a plain Python object with the same
fields and methods, so the same source runs un-jitted with the same bits.

The numba type of each struct class (`<Name>Type`) is set in its module, so numba's disk cache
finds it by name, and its constructor is compiled once per field types and cached like any other
function of the core.
"""

from __future__ import annotations

import inspect
import sys
from collections.abc import Callable
from typing import Any, ClassVar, Self, TypeVar, dataclass_transform

from rtneat.jit import jit_enabled, numba_module

T = TypeVar("T")

_PROXIES: dict[type, type] = {}  # numba type class -> its struct class (for `generic`)


def _bind(cls: Any, args: tuple[Any, ...], kwargs: dict[str, Any]) -> list[Any]:
    fields = cls._fields
    if len(args) > len(fields):
        raise TypeError(f"{cls.__name__} takes {len(fields)} fields, got {len(args)}")
    values = list(args)
    for name in fields[len(args) :]:
        if name not in kwargs:
            raise TypeError(f"{cls.__name__}: missing field {name!r}")
        values.append(kwargs.pop(name))
    if kwargs:
        raise TypeError(f"{cls.__name__}: no field {sorted(kwargs)[0]!r}")
    return values


class _Fields:
    """What a struct offers Python, jitted or not: its fields by name, `_fields`, `_replace`."""

    _fields: ClassVar[tuple[str, ...]] = ()

    def _replace(self, **changes: Any) -> Self:
        """A new struct with `changes`, the other fields the same objects."""
        values = {name: changes.pop(name, getattr(self, name)) for name in self._fields}
        if changes:
            raise TypeError(f"{type(self).__name__}: no field {sorted(changes)[0]!r}")
        return type(self)(**values)

    def __setattr__(self, name: str, value: Any) -> None:
        if name not in self._fields:  # numba's own slots (`_type`, `_meminfo`)
            object.__setattr__(self, name, value)
            return
        raise AttributeError(f"{type(self).__name__} fields are fixed: use _replace({name}=...)")

    def __repr__(self) -> str:
        return f"{type(self).__name__}({', '.join(self._fields)})"


if jit_enabled():
    numba_module()
    from numba.core import types as _types
    from numba.experimental import structref as _structref

    class Struct(_Fields, _structref.StructRefProxy):
        """The base of every `@struct` class: a numba structref whose fields Python reads from
        the values it was made of."""

        _make: ClassVar[Callable[..., Any]]

        def __new__(cls, *args: Any, **kwargs: Any) -> Self:
            values = _bind(cls, args, kwargs)
            self = cls._make(*values)
            object.__getattribute__(self, "__dict__").update(zip(cls._fields, values, strict=True))
            return self

        def __getattr__(self, name: str) -> Any:
            # Only a struct that compiled code made and returned lacks the values.
            if name in type(self)._fields:
                value = _getter(type(self), name)(self)
                object.__getattribute__(self, "__dict__")[name] = value
                return value
            raise AttributeError(name)

    def _unliteral(self: Any, fields: Any) -> Any:
        return tuple((name, _types.unliteral(typ)) for name, typ in fields)

    def _compiled_in(module: str, name: str, source: str, scope: dict[str, Any]) -> Any:
        """`source`'s function `name`, compiled on first call and cached on disk as a function
        of `module`'s file (numba keys its cache by the defining file and the name)."""
        from rtneat.jit import jit

        namespace = {"__name__": module, **scope}
        filename = sys.modules[module].__file__ or module
        exec(compile(source, filename, "exec"), namespace)  # noqa: S102 - a fixed template
        return jit(namespace[name])

    def _getter(cls: type, field: str) -> Any:
        getters = cls.__dict__.get("_getters")
        if getters is None:
            getters = {}
            type.__setattr__(cls, "_getters", getters)
        if field not in getters:
            name = f"_get_{cls.__name__}_{field}"
            source = f"def {name}(s):\n    return s.{field}\n"
            getters[field] = _compiled_in(cls.__module__, name, source, {})
        return getters[field]

    def _define(cls: Any, fields: tuple[str, ...]) -> None:
        module = sys.modules[cls.__module__]
        typename = f"{cls.__name__}Type"
        typeclass = type(
            typename,
            (_types.StructRef,),
            {"preprocess_fields": _unliteral, "__module__": cls.__module__,
             "__qualname__": typename},
        )  # fmt: skip
        _structref.register(typeclass)
        setattr(module, typename, typeclass)  # found by name when numba's cache loads a type
        _structref.define_constructor(cls, typeclass, fields)
        _structref.define_boxing(typeclass, cls)
        params = ", ".join(fields)
        name = f"_new_{cls.__name__}"
        source = f"def {name}({params}):\n    return {cls.__name__}({params})\n"
        type.__setattr__(
            cls, "_make", _compiled_in(cls.__module__, name, source, {cls.__name__: cls})
        )
        _PROXIES[typeclass] = cls

else:

    class Struct(_Fields):  # type: ignore[no-redef]
        """The base of every `@struct` class: without the compiler, a plain object."""

        def __init__(self, *args: Any, **kwargs: Any) -> None:
            for name, value in zip(self._fields, _bind(type(self), args, kwargs), strict=True):
                object.__setattr__(self, name, value)

    def _define(cls: Any, fields: tuple[str, ...]) -> None:
        pass


@dataclass_transform()
def struct(cls: type[T]) -> type[T]:
    """Make `cls` (a subclass of `Struct` whose annotations are its fields, in order) a struct
    that compiled code takes by reference and reads by field name."""
    fields = tuple(name for name in inspect.get_annotations(cls) if name != "_fields")
    type.__setattr__(cls, "_fields", fields)
    _define(cls, fields)
    return cls


def struct_class(numba_type: Any) -> type | None:
    """The `@struct` class of a numba type, or None if it is not one's."""
    return _PROXIES.get(type(numba_type))
