"""The Cyclone DDS layer: loopback config, DDS type generation, raw-bytes readers and writers.

Samples are written and taken as already-serialized CDR bytes through cyclonedds' C layer
(``ddspy_write`` / ``ddspy_take``), so that exactly one serializer (rosbags', see
``messages``) defines the wire form. The ``IdlStruct`` classes generated here from the same
definitions only give topics their DDS type name (``pkg::msg::dds_::Name_``) and XTypes type
information; they are final, keyless and XCDR1 like rmw_cyclonedds_cpp's types.
"""

from __future__ import annotations

import contextlib
import os
import threading
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

from rosbags.typesys.base import Nodetype

from arm_tools.embedded import messages

CONFIG_FILE = "cyclonedds-loopback.xml"
_MASK_ANY = 3 | 12 | 112  # SampleState.Any | ViewState.Any | InstanceState.Any
REQUEST_HEADER_SIZE = 16  # uint64 guid + int64 seq (rmw_cyclonedds cdds_request_header_t)


def loopback_config_path() -> Path:
    """The shipped loopback-only Cyclone DDS configuration."""
    return Path(str(resources.files("arm_tools") / "config" / CONFIG_FILE))


def ensure_dds_config() -> str:
    """Point CYCLONEDDS_URI at the loopback config unless the user set it; returns the value.

    Cyclone reads the variable when the first participant of the process is created, so this
    runs before any participant exists (``participant()`` calls it).
    """
    current = os.environ.get("CYCLONEDDS_URI")
    if current:
        return current
    uri = loopback_config_path().as_uri()
    os.environ["CYCLONEDDS_URI"] = uri
    return uri


def domain_id_from_env() -> int:
    """ROS_DOMAIN_ID (0 when unset), validated like rcl (0..232)."""
    raw = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if not raw:
        return 0
    try:
        value = int(raw)
    except ValueError as exc:
        raise ValueError(f"ROS_DOMAIN_ID must be an integer, got {raw!r}") from exc
    if not 0 <= value <= 232:
        raise ValueError(f"ROS_DOMAIN_ID must be in [0, 232], got {value}")
    return value


# --------------------------------------------------------------------------- types


def _idl_base(base: str, bound: int) -> Any:
    from cyclonedds.idl import types as t

    if base == "string":
        bounded: Any = t.bounded_str  # cyclonedds' annotations are not typing generics
        return bounded[bound] if bound else str
    mapping = {
        "bool": bool,
        "byte": t.byte,
        "char": t.uint8,  # rosidl maps char to uint8
        "int8": t.int8,
        "uint8": t.uint8,
        "int16": t.int16,
        "uint16": t.uint16,
        "int32": t.int32,
        "uint32": t.uint32,
        "int64": t.int64,
        "uint64": t.uint64,
        "float32": t.float32,
        "float64": t.float64,
    }
    return mapping[base]


def _idl_field(desc: Any) -> Any:
    from cyclonedds.idl import types as t

    kind, detail = desc
    if kind == Nodetype.BASE:
        return _idl_base(*detail)
    if kind == Nodetype.NAME:
        return idl_struct(detail)
    sub, length = detail
    inner = _idl_field(sub)
    array: Any = t.array
    sequence: Any = t.sequence
    if kind == Nodetype.ARRAY:
        return array[inner, length]
    return sequence[inner, length] if length else sequence[inner]


def dds_type_name(type_name: str) -> str:
    """``pkg/msg/Name`` -> ``pkg::msg::dds_::Name_`` (also ``pkg/srv/X_Request``)."""
    pkg, kind, name = type_name.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


@cache
def idl_struct(type_name: str, request_header: bool = False) -> Any:
    """A final, keyless IdlStruct class for ``type_name`` (with the 16-byte header if asked)."""
    from cyclonedds.idl import make_idl_struct
    from cyclonedds.idl import types as t

    _consts, fields = messages.fielddefs()[type_name]
    members: dict[str, Any] = {}
    if request_header:
        members["client_guid"] = t.uint64
        members["sequence_number"] = t.int64
    for name, desc in fields:
        members[name] = _idl_field(desc)
    class_name = type_name.split("/")[-1] + "_"
    return make_idl_struct(class_name, dds_type_name(type_name), members)


# --------------------------------------------------------------------------- entities


def delete_entity(entity: Any) -> None:
    """Delete a DDS entity now instead of at garbage collection (idempotent)."""
    entity.__del__()


_MAX_TRIGGERED = 1024


@cache
def _ddsc() -> Any:
    """Our own handle on the Cyclone C library (own ctypes prototypes, none shared)."""
    import ctypes

    from cyclonedds.core import Entity

    lib = ctypes.CDLL(Entity._dll_handle._name)
    i32, iptr = ctypes.c_int32, ctypes.c_ssize_t
    lib.dds_create_waitset.argtypes, lib.dds_create_waitset.restype = [i32], i32
    lib.dds_waitset_attach.argtypes, lib.dds_waitset_attach.restype = [i32, i32, iptr], i32
    lib.dds_waitset_detach.argtypes, lib.dds_waitset_detach.restype = [i32, i32], i32
    lib.dds_waitset_wait.argtypes = [i32, ctypes.POINTER(iptr), ctypes.c_size_t, ctypes.c_int64]
    lib.dds_waitset_wait.restype = i32
    lib.dds_delete.argtypes, lib.dds_delete.restype = [i32], i32
    return lib


class WaitSet:
    """A DDS waitset that reports *which* conditions triggered (attach argument = entity).

    cyclonedds-python's WaitSet only returns a count, which would make executors poll every
    reader after each wake-up; with the triggered list they take from exactly those readers.
    """

    def __init__(self, participant_ref: int) -> None:
        import ctypes

        self._lib = _ddsc()
        self._ref = self._lib.dds_create_waitset(participant_ref)
        if self._ref < 0:
            raise RuntimeError(f"dds_create_waitset failed ({self._ref})")
        self._buffer = (ctypes.c_ssize_t * _MAX_TRIGGERED)()
        self._deleted = False

    def attach(self, entity_ref: int) -> None:
        ret = self._lib.dds_waitset_attach(self._ref, entity_ref, entity_ref)
        if ret < 0:
            raise RuntimeError(f"dds_waitset_attach failed ({ret})")

    def detach(self, entity_ref: int) -> None:
        if not self._deleted:
            self._lib.dds_waitset_detach(self._ref, entity_ref)

    def wait(self, timeout_ns: int) -> list[int] | None:
        """Entities that triggered (empty on timeout); None if the waitset is gone."""
        n = self._lib.dds_waitset_wait(self._ref, self._buffer, _MAX_TRIGGERED, timeout_ns)
        if n < 0:
            return None
        return self._buffer[: min(n, _MAX_TRIGGERED)]

    def delete(self) -> None:
        if not self._deleted:
            self._deleted = True
            self._lib.dds_delete(self._ref)


_INFINITE_NS = 0x7FFFFFFFFFFFFFFF  # DDS_INFINITY


class Participant:
    """One DDS participant per context, with a waitset that executors block on."""

    def __init__(self, domain_id: int) -> None:
        from cyclonedds.core import GuardCondition
        from cyclonedds.domain import DomainParticipant

        ensure_dds_config()
        self.domain_id = domain_id
        from cyclonedds.qos import Policy, Qos

        # rcl's default enclave, as rmw_cyclonedds puts it in the participant's USER_DATA.
        self.dp = DomainParticipant(domain_id, qos=Qos(Policy.Userdata(b"enclave=/;")))
        self.waitset = WaitSet(self.dp._ref)
        self.guard = GuardCondition(self.dp)
        self.waitset.attach(self.guard._ref)
        self._topics: dict[tuple[str, str, bool], Any] = {}
        self._lock = threading.Lock()
        self._closed = False
        self._woken = False  # mirrors the guard, so idle waits cost no extra C calls
        self._wake_lock = threading.Lock()

    @property
    def gid(self) -> bytes:
        return bytes(self.dp.guid.bytes)

    def topic(self, dds_name: str, type_name: str, request_header: bool = False) -> Any:
        """The (shared) Topic entity of ``dds_name`` with the DDS type of ``type_name``."""
        from cyclonedds.topic import Topic

        key = (dds_name, type_name, request_header)
        with self._lock:
            topic = self._topics.get(key)
            if topic is None:
                topic = Topic(self.dp, dds_name, idl_struct(type_name, request_header))
                self._topics[key] = topic
            return topic

    def wake(self) -> None:
        """Make a blocked ``wait`` return (new entities, shutdown, completed futures)."""
        with self._wake_lock:
            if not self._woken:
                self._woken = True
                self.guard.set(True)

    def wait(self, timeout_ns: int) -> set[int]:
        """Block up to ``timeout_ns`` (<0: forever); the refs of the triggered conditions."""
        if self._closed:
            return set()
        triggered = self.waitset.wait(_INFINITE_NS if timeout_ns < 0 else timeout_ns)
        if triggered is None:
            if self._closed:  # deleted by a shutdown in another thread
                return set()
            raise RuntimeError("waiting on the DDS waitset failed")
        if self._woken:
            with self._wake_lock:
                self._woken = False
                self.guard.set(False)
        return set(triggered)

    def close(self) -> None:
        """Delete the participant and everything in it (peers see it leave at once)."""
        self._closed = True
        self._topics.clear()
        self.waitset.delete()
        delete_entity(self.guard)
        delete_entity(self.dp)


def _matched_handles(query: Any) -> list[int]:
    """cyclonedds-python counts, then fills: a match in between raises IndexError; retry."""
    for _ in range(5):
        try:
            return list(query())
        except IndexError:
            continue
    return []


class RawWriter:
    """A DataWriter that writes pre-serialized CDR bytes."""

    def __init__(self, participant: Participant, topic: Any, qos: Any) -> None:
        from cyclonedds.pub import DataWriter

        self._writer = DataWriter(participant.dp, topic, qos=qos)
        self._ref = self._writer._ref
        from cyclonedds._clayer import ddspy_write

        self._write = ddspy_write

    def write(self, data: bytes) -> None:
        ret = self._write(self._ref, data)
        if ret < 0:
            from cyclonedds.core import DDSException

            raise DDSException(ret, "while writing a sample")

    def wait_for_acks(self, timeout_s: float) -> bool:
        """Whether every reliable reader acknowledged all samples within ``timeout_s``."""
        try:
            return bool(self._writer.wait_for_acks(int(timeout_s * 1e9)))
        except Exception:  # timeout is reported as an exception by cyclonedds-python
            return False

    @property
    def instance_handle(self) -> int:
        """The writer's 64-bit instance handle as unsigned (rmw_cyclonedds's ``pubiid``)."""
        return int(self._writer.instance_handle) & 0xFFFFFFFFFFFFFFFF

    @property
    def gid(self) -> bytes:
        return bytes(self._writer.guid.bytes)

    def matched_count(self) -> int:
        # One C call; get_matched_subscriptions() makes two and races with new matches.
        return int(self._writer.get_publication_matched_status().current_count)

    def matched_subscriptions(self) -> list[Any]:
        from cyclonedds.builtin import DcpsEndpoint

        out: list[DcpsEndpoint] = []
        for handle in _matched_handles(self._writer.get_matched_subscriptions):
            try:
                data = self._writer.get_matched_subscription_data(handle)
            except Exception:  # the reader left between the two calls
                continue
            if data is not None:
                out.append(data)
        return out

    def close(self) -> None:
        delete_entity(self._writer)


class RawReader:
    """A DataReader whose samples come out as ``(bytes, SampleInfo)``, attached to a waitset."""

    def __init__(self, participant: Participant, topic: Any, qos: Any) -> None:
        from cyclonedds._clayer import ddspy_take
        from cyclonedds.core import ReadCondition
        from cyclonedds.sub import DataReader

        self._participant = participant
        self._reader = DataReader(participant.dp, topic, qos=qos)
        self._ref = self._reader._ref
        self._take = ddspy_take
        self._condition = ReadCondition(self._reader, _MASK_ANY)
        self.condition_ref: int = self._condition._ref  # what the waitset reports
        participant.waitset.attach(self.condition_ref)

    def take(self, limit: int = 256) -> list[tuple[bytes, Any]]:
        """Up to ``limit`` valid samples (invalid ones - dispose/unregister notices - dropped)."""
        ret = self._take(self._ref, _MASK_ANY, limit)
        if isinstance(ret, int):
            return []
        return [(data, info) for data, info in ret if info.valid_data]

    @property
    def gid(self) -> bytes:
        return bytes(self._reader.guid.bytes)

    def matched_publications(self) -> list[Any]:
        out = []
        for handle in _matched_handles(self._reader.get_matched_publications):
            try:
                out.append(self._reader.get_matched_publication_data(handle))
            except Exception:
                continue
        return out

    def matched_count(self) -> int:
        return int(self._reader.get_subscription_matched_status().current_count)

    def matched_publication(self, handle: int) -> Any:
        """Discovery data of the matched writer with this instance handle (None if gone)."""
        try:
            return self._reader.get_matched_publication_data(handle)
        except Exception:
            return None

    def close(self) -> None:
        # The waitset may already be gone at interpreter teardown.
        with contextlib.suppress(Exception):
            self._participant.waitset.detach(self.condition_ref)
        delete_entity(self._condition)
        delete_entity(self._reader)
