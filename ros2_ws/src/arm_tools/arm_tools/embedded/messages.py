"""Message and service classes generated at run time from the interface definitions.

The definitions are the ones real ROS 2 builds from (``arm_tools.interfaces.typestore()``:
rosbags' Jazzy store plus the project's ``.msg``/``.srv`` files). Each generated class mirrors
what rosidl_generator_py makes for rclpy:

* keyword constructor with every field optional, defaults zero / ``""`` / ``False`` / empty /
  default-constructed nested message; constants as class attributes;
* assignment checks the type and range of the value and raises ``FieldTypeError`` (a
  ``TypeError``) or ``FieldValueError`` (a ``ValueError``) naming the field, where rclpy raises
  ``AssertionError``;
* ``__eq__``, ``__repr__``, ``get_fields_and_field_types()``.

Differences from rclpy, on purpose:

* numeric arrays and sequences (``float64[]``, ``uint8[3]``, ``bool[]``...) are numpy arrays
  (rclpy: ``array.array`` for sequences, numpy for fixed arrays). Assignment accepts what rclpy
  accepts (list/tuple of the right Python type, ``array.array``) and numpy arrays of a matching
  kind; real rclpy rejects numpy arrays for *sequences*, so portable code assigns ``.tolist()``
  or a list.
* ``byte`` and ``char`` are ints in [0, 255] (rclpy: ``bytes`` of length 1 for ``byte``).
* default values written in ``.msg`` files (``float64 x 1.5``) are not applied (rosbags' parser
  drops them); no message of this project uses them.
* field names that are Python keywords get a trailing ``_`` (rosbags' rule, as rclpy does).

Serialization is rosbags' CDR (XCDR1, little endian), so bytes on the wire equal
``typestore.serialize_cdr`` by construction (padded with zeros to a multiple of 4, as Cyclone).
"""

from __future__ import annotations

import array
import math
import struct
from collections.abc import Callable, Iterator, Mapping
from functools import cache
from typing import Any, ClassVar, cast

import numpy as np
from rosbags.serde import SerdeError
from rosbags.typesys.base import Nodetype
from rosbags.typesys.store import Typestore

from arm_tools import interfaces
from arm_tools.errors import FieldTypeError, FieldValueError, SerializationError, UnknownTypeError

_INT_RANGES: dict[str, tuple[int, int]] = {
    "byte": (0, 255),
    "char": (0, 255),
    "uint8": (0, 255),
    "int8": (-(2**7), 2**7 - 1),
    "uint16": (0, 2**16 - 1),
    "int16": (-(2**15), 2**15 - 1),
    "uint32": (0, 2**32 - 1),
    "int32": (-(2**31), 2**31 - 1),
    "uint64": (0, 2**64 - 1),
    "int64": (-(2**63), 2**63 - 1),
}
_FLOAT_MAX = {"float32": 3.4028234663852886e38, "float64": 1.7976931348623157e308}
_DTYPES: dict[str, Any] = {
    "bool": np.bool_,
    "byte": np.uint8,
    "char": np.uint8,
    "uint8": np.uint8,
    "int8": np.int8,
    "uint16": np.uint16,
    "int16": np.int16,
    "uint32": np.uint32,
    "int32": np.int32,
    "uint64": np.uint64,
    "int64": np.int64,
    "float32": np.float32,
    "float64": np.float64,
}
# rosidl's names for ``get_fields_and_field_types`` (rosidl_generator_py).
_IDL_NAMES = {
    "bool": "boolean",
    "byte": "octet",
    "char": "uint8",
    "float32": "float",
    "float64": "double",
    "string": "string",
}

Validator = Callable[[Any], Any]
_MISSING = object()


class Message:
    """Base of every generated message class."""

    __slots__ = ()
    _type_name: ClassVar[str] = ""
    _fields: ClassVar[tuple[str, ...]] = ()
    _validators: ClassVar[dict[str, Validator]] = {}
    _defaults: ClassVar[dict[str, Callable[[], Any]]] = {}
    _field_types: ClassVar[dict[str, str]] = {}
    _slots: ClassVar[tuple[tuple[str, Any, Callable[[], Any]], ...]] = ()

    def __init__(self, **kwargs: Any) -> None:
        validators = self._validators
        if kwargs:
            for key in kwargs:
                if key not in validators:
                    unknown = sorted(k for k in kwargs if k not in validators)
                    raise TypeError(
                        f"{self._type_name}: invalid arguments passed to constructor: "
                        + ", ".join(unknown)
                    )
            for name, setter, default in self._slots:
                value = kwargs.get(name, _MISSING)
                setter(self, default() if value is _MISSING else validators[name](value))
        else:
            for _name, setter, default in self._slots:
                setter(self, default())

    def __setattr__(self, name: str, value: Any) -> None:
        validator = self._validators.get(name)
        if validator is None:
            raise AttributeError(f"{self._type_name} has no field {name!r}")
        object.__setattr__(self, name, validator(value))

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return False
        for name in self._fields:
            mine, theirs = getattr(self, name), getattr(other, name)
            if isinstance(mine, np.ndarray) or isinstance(theirs, np.ndarray):
                if not np.array_equal(mine, theirs):
                    return False
            elif mine != theirs:
                return False
        return True

    __hash__ = None  # type: ignore[assignment]  # mutable, like rclpy messages

    def __reduce__(self) -> tuple[Any, ...]:
        # Classes are generated at run time, so pickle by type name (copy, multiprocessing).
        return (_rebuild, (self._type_name, {n: getattr(self, n) for n in self._fields}))

    def __repr__(self) -> str:
        pkg, kind, name = self._type_name.split("/")
        args = ", ".join(f"{f}={_short_repr(getattr(self, f))}" for f in self._fields)
        return f"{pkg}.{kind}.{name}({args})"

    @classmethod
    def get_fields_and_field_types(cls) -> dict[str, str]:
        """Field name -> rosidl type string (``double``, ``sequence<string>``, ...)."""
        return dict(cls._field_types)


def _rebuild(type_name: str, values: dict[str, Any]) -> Message:
    msg = cast(Message, get_message(type_name)())
    for name, value in values.items():
        setattr(msg, name, value)
    return msg


def _short_repr(value: Any) -> str:
    if isinstance(value, np.ndarray):
        return f"array({value.tolist()!r})"
    return repr(value)


class ServiceType:
    """Base of generated service classes: ``Request`` and ``Response`` message classes."""

    Request: ClassVar[type[Message]]
    Response: ClassVar[type[Message]]
    _type_name: ClassVar[str] = ""


# --------------------------------------------------------------------------- validators


def _check_primitive(field: str, base: str) -> Validator:
    if base == "bool":

        def check_bool(value: Any) -> bool:
            if not isinstance(value, bool | np.bool_):
                raise FieldTypeError(f"The '{field}' field must be of type 'bool'")
            return bool(value)

        return check_bool
    if base in _INT_RANGES:
        low, high = _INT_RANGES[base]

        def check_int(value: Any) -> int:
            if not isinstance(value, int | np.integer):
                raise FieldTypeError(f"The '{field}' field must be of type 'int' ({base})")
            if not low <= value <= high:
                raise FieldValueError(
                    f"The '{field}' field must be an integer in [{low}, {high}], got {value}"
                )
            return int(value)

        return check_int
    if base in _FLOAT_MAX:
        limit = _FLOAT_MAX[base]

        def check_float(value: Any) -> float:
            if not isinstance(value, float | np.floating):
                raise FieldTypeError(
                    f"The '{field}' field must be of type 'float' ({base}), "
                    f"got {type(value).__name__}"
                )
            if -limit <= value <= limit or not math.isfinite(value):
                return float(value)
            raise FieldValueError(f"The '{field}' field is out of range for {base}: {value}")

        return check_float
    raise UnknownTypeError(f"unsupported primitive type {base!r} of field {field!r}")


def _check_string(field: str, bound: int) -> Validator:
    def check_string(value: Any) -> str:
        if not isinstance(value, str):
            raise FieldTypeError(f"The '{field}' field must be of type 'str'")
        if bound and len(value) > bound:
            raise FieldValueError(f"The '{field}' field must be a string of length <= {bound}")
        return value

    return check_string


def _size_error(field: str, count: int, length: int, bounded: bool) -> FieldValueError:
    if bounded:
        return FieldValueError(
            f"The '{field}' field must have at most {length} elements, got {count}"
        )
    return FieldValueError(f"The '{field}' field must have exactly {length} elements, got {count}")


def _check_numeric_seq(field: str, base: str, length: int, bounded: bool) -> Validator:
    """numpy-backed ``T[N]`` (fixed, ``bounded=False``) or ``T[]``/``T[<=N]`` (``bounded=True``)."""
    dtype = np.dtype(_DTYPES[base])
    element = _check_primitive(f"{field}[]", base)
    # Elements of exactly this type need no per-element call (float32 still needs its range).
    fast_type: Any = {"f": float, "i": int, "u": int, "b": bool}[dtype.kind]
    if base == "float32":
        fast_type = None
    kind_ok = {"b": "b", "i": "iub", "u": "iub", "f": "f"}[dtype.kind]

    def check_seq(value: Any) -> np.ndarray:
        if isinstance(value, np.ndarray):
            if value.ndim != 1 or value.dtype.kind not in kind_ok:
                raise FieldTypeError(
                    f"The '{field}' field must be a 1-D sequence of {base}, "
                    f"got an array of {value.dtype} with shape {value.shape}"
                )
            if dtype.kind in "iu" and value.size and value.dtype != dtype:
                info = np.iinfo(dtype)
                if value.min() < info.min or value.max() > info.max:
                    raise FieldValueError(f"The '{field}' field has values out of range for {base}")
            out = value.astype(dtype, copy=False)
        elif isinstance(value, array.array):
            out = np.array(value, dtype=dtype)
        elif isinstance(value, list | tuple | range):
            if not all(type(item) is fast_type for item in value):
                for item in value:  # the slow path names the offending element
                    element(item)
            try:
                out = np.array(value, dtype=dtype)
            except OverflowError as exc:
                raise FieldValueError(
                    f"The '{field}' field has values out of range for {base}"
                ) from exc
        elif isinstance(value, bytes | bytearray) and dtype == np.uint8:
            out = np.frombuffer(bytes(value), dtype=np.uint8).copy()
        else:
            raise FieldTypeError(
                f"The '{field}' field must be a sequence of {base}, got {type(value).__name__}"
            )
        count = out.shape[0]
        if (bounded and length and count > length) or (not bounded and count != length):
            raise _size_error(field, count, length, bounded)
        return out

    return check_seq


def _check_list(field: str, item: Validator, length: int, bounded: bool) -> Validator:
    def check_list(value: Any) -> list[Any]:
        if isinstance(value, str | bytes) or not isinstance(value, list | tuple):
            raise FieldTypeError(f"The '{field}' field must be a list, got {type(value).__name__}")
        count = len(value)
        if (bounded and length and count > length) or (not bounded and count != length):
            raise _size_error(field, count, length, bounded)
        return [item(v) for v in value]

    return check_list


def _check_nested(field: str, cls: type[Message]) -> Validator:
    def check_nested(value: Any) -> Message:
        if type(value) is not cls:
            raise FieldTypeError(
                f"The '{field}' field must be a {cls._type_name}, got {type(value).__name__}"
            )
        return value

    return check_nested


# --------------------------------------------------------------------------- generation


def _field_spec(
    field: str, desc: Any, classes: Callable[[str], type[Message]]
) -> tuple[Validator, Callable[[], Any], str]:
    """Validator, default factory and rosidl type string of one field."""
    kind, detail = desc
    if kind == Nodetype.BASE:
        base, bound = detail
        if base == "string":
            idl = f"string<={bound}" if bound else "string"
            return _check_string(field, bound), str, idl
        zero: Any = False if base == "bool" else 0.0 if base in _FLOAT_MAX else 0
        return _check_primitive(field, base), lambda: zero, _IDL_NAMES.get(base, base)
    if kind == Nodetype.NAME:
        cls = classes(detail)
        pkg, _, name = detail.split("/")
        return _check_nested(field, cls), cls, f"{pkg}/{name}"
    sub, length = detail
    bounded = kind == Nodetype.SEQUENCE
    sub_kind, sub_detail = sub
    if sub_kind == Nodetype.BASE and sub_detail[0] != "string":
        base = sub_detail[0]
        dtype = _DTYPES[base]
        check = _check_numeric_seq(field, base, length, bounded)
        n = 0 if bounded else length
        element_idl = _IDL_NAMES.get(base, base)

        def default_array() -> np.ndarray:
            return np.zeros(n, dtype=dtype)

        return check, default_array, _container_idl(element_idl, length, bounded)
    if sub_kind == Nodetype.BASE:
        item = _check_string(f"{field}[]", sub_detail[1])
        element_idl = f"string<={sub_detail[1]}" if sub_detail[1] else "string"

        def default_strings() -> list[Any]:
            return [] if bounded else [""] * length

        return (
            _check_list(field, item, length, bounded),
            default_strings,
            _container_idl(element_idl, length, bounded),
        )
    cls = classes(sub_detail)
    pkg, _, name = sub_detail.split("/")

    def default_messages() -> list[Any]:
        return [] if bounded else [cls() for _ in range(length)]

    return (
        _check_list(field, _check_nested(f"{field}[]", cls), length, bounded),
        default_messages,
        _container_idl(f"{pkg}/{name}", length, bounded),
    )


def _container_idl(element: str, length: int, bounded: bool) -> str:
    if not bounded:
        return f"{element}[{length}]"
    return f"sequence<{element}, {length}>" if length else f"sequence<{element}>"


def normalize_type_name(type_name: str) -> str:
    """``pkg/Name`` -> ``pkg/msg/Name``; ``pkg/msg/Name`` unchanged."""
    parts = type_name.strip().split("/")
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    if len(parts) == 3 and all(parts):
        return type_name.strip()
    raise UnknownTypeError(f"invalid type name {type_name!r} (expected 'pkg/msg/Name')")


class _Registry:
    """Generated classes by type name, and the rosbags store whose wire constructors build them."""

    def __init__(self) -> None:
        self.classes: dict[str, type[Message]] = {}
        self.services: dict[str, type[ServiceType]] = {}
        base = interfaces.typestore()
        self.fielddefs = base.fielddefs
        self.store = Typestore()
        self.store.fielddefs = base.fielddefs
        # get_msgdef() looks the constructor up in .types; the deserializers call it with the
        # field values in order, so hand it the generated class's fast wire constructor.
        self.store.types = cast(Any, _WireConstructors(self))

    def message(self, type_name: str) -> type[Message]:
        cls = self.classes.get(type_name)
        if cls is not None:
            return cls
        if type_name not in self.fielddefs:
            raise UnknownTypeError(f"unknown message type {type_name!r}")
        consts, fields = self.fielddefs[type_name]
        names: list[str] = []
        validators: dict[str, Validator] = {}
        defaults: dict[str, Callable[[], Any]] = {}
        field_types: dict[str, str] = {}
        for raw_name, desc in fields:
            name = _normalize_fieldname(raw_name)
            validators[name], defaults[name], field_types[name] = _field_spec(
                name, desc, self.message
            )
            names.append(name)
        namespace: dict[str, Any] = {
            "__slots__": tuple(names),
            "_type_name": type_name,
            "_fields": tuple(names),
            "_validators": validators,
            "_defaults": defaults,
            "_field_types": field_types,
            "__module__": type_name.split("/")[0] + "." + type_name.split("/")[1],
        }
        for const_name, _const_type, const_value in consts:
            namespace[const_name] = const_value
        cls = cast(type[Message], type(type_name.split("/")[-1], (Message,), namespace))
        cast(Any, cls)._from_wire = _wire_constructor(cls, names)
        # (name, slot setter, default factory): the constructor's loop without lookups.
        cast(Any, cls)._slots = tuple(
            (n, cast(Any, cls.__dict__[n]).__set__, defaults[n]) for n in names
        )
        self.classes[type_name] = cls
        return cls

    def service(self, type_name: str) -> type[ServiceType]:
        srv = self.services.get(type_name)
        if srv is not None:
            return srv
        parts = type_name.strip().split("/")
        if len(parts) == 2:
            parts = [parts[0], "srv", parts[1]]
        name = "/".join(parts)
        if len(parts) != 3 or parts[1] != "srv" or name + "_Request" not in self.fielddefs:
            raise UnknownTypeError(f"unknown service type {type_name!r}")
        namespace = {
            "Request": self.message(name + "_Request"),
            "Response": self.message(name + "_Response"),
            "_type_name": name,
            "__module__": f"{parts[0]}.srv",
        }
        srv = cast(type[ServiceType], type(parts[2], (ServiceType,), namespace))
        self.services[type_name] = srv
        return srv


class _WireConstructors(dict[str, Any]):
    """``Typestore.types`` stand-in that generates classes on first use."""

    def __init__(self, registry: _Registry) -> None:
        super().__init__()
        self._registry = registry

    def __missing__(self, type_name: str) -> Any:
        ctor = cast(Any, self._registry.message(type_name))._from_wire
        self[type_name] = ctor
        return ctor


def _wire_constructor(cls: type[Message], names: list[str]) -> Callable[..., Message]:
    """Construct without validation (values come from the deserializer, already typed)."""
    setters = [cast(Any, cls.__dict__[n]).__set__ for n in names]
    new = object.__new__

    def from_wire(*values: Any) -> Message:
        obj = new(cls)
        for setter, value in zip(setters, values, strict=True):
            setter(obj, value)
        return obj

    return from_wire


def _normalize_fieldname(name: str) -> str:
    from rosbags.typesys.base import normalize_fieldname

    return normalize_fieldname(name)


@cache
def registry() -> _Registry:
    """The process-wide registry (built on first use)."""
    return _Registry()


_by_name: dict[str, type[Any]] = {}


def get_message(type_name: str) -> type[Any]:
    """Message class for ``pkg/msg/Name`` (or ``pkg/Name``); ``UnknownTypeError`` if unknown."""
    cls = _by_name.get(type_name)
    if cls is None:
        cls = _by_name[type_name] = registry().message(normalize_type_name(type_name))
    return cls


def get_service(type_name: str) -> type[Any]:
    """Service class (with ``.Request``/``.Response``) for ``pkg/srv/Name``."""
    return registry().service(type_name)


def type_name_of(msg_or_cls: Any) -> str:
    """``pkg/msg/Name`` of a generated message (class or instance)."""
    name = getattr(msg_or_cls, "_type_name", None)
    if not isinstance(name, str) or not name:
        raise TypeError(f"{msg_or_cls!r} is not a message of arm_tools")
    return name


def validate(msg: Message, _path: str = "", _root: str = "") -> None:
    """Re-check every field (lists mutated in place bypass assignment checks)."""
    root = _root or msg._type_name
    for name in msg._fields:
        value = getattr(msg, name)
        try:
            msg._validators[name](value)
        except (TypeError, ValueError) as exc:
            raise type(exc)(f"{exc} (at {_path}{name} of {root})") from None
        if isinstance(value, Message):
            validate(value, f"{_path}{name}.", root)
        elif isinstance(value, list):
            for i, item in enumerate(value):
                if isinstance(item, Message):
                    validate(item, f"{_path}{name}[{i}].", root)


def serialize(msg: Message) -> bytes:
    """XCDR1 little-endian bytes (with the 4-byte encapsulation, padded to a multiple of 4).

    A message that cannot be encoded (e.g. a list field appended to with a wrong element) raises
    the ``FieldTypeError``/``FieldValueError`` naming the field.
    """
    type_name = msg._type_name
    try:
        raw = registry().store.serialize_cdr(msg, type_name, little_endian=True)
    except (AttributeError, TypeError, ValueError, struct.error) as exc:
        validate(msg)  # raises the precise field error
        raise SerializationError(f"cannot serialize {type_name}: {exc}") from exc
    data = raw.tobytes()
    pad = -len(data) % 4
    return data + b"\0" * pad if pad else data


def deserialize(data: bytes | bytearray | memoryview, type_name: str) -> Any:
    """Message from CDR bytes; ``SerializationError`` if they do not decode as ``type_name``."""
    # A writable buffer makes the numpy arrays of the message writable (rclpy's are mutable).
    buf = memoryview(bytearray(data))
    try:
        return registry().store.deserialize_cdr(buf, type_name)
    except (SerdeError, IndexError, ValueError, TypeError) as exc:
        raise SerializationError(
            f"malformed {type_name} sample ({len(data)} bytes): {exc}"
        ) from exc


def iter_fields(msg: Message) -> Iterator[tuple[str, Any]]:
    """``(name, value)`` pairs in definition order."""
    for name in msg._fields:
        yield name, getattr(msg, name)


def fielddefs() -> Mapping[str, Any]:
    """All known type definitions (rosbags layout)."""
    return registry().fielddefs
