"""Model parameters: links, passive joints, gravity, torque limits, friction; validation and YAML.

YAML schema (SI units; every key but ``links`` is optional)::

    name: my_arm                 # defaults to the file stem
    description: free text
    links:                       # base to tip
      - {mass: 1.285, length: 0.34, com: 0.17, inertia: 0.01218}
      - mass: 0.1                # a flexible link (Chen 2007, assumed modes)
        length: 0.5
        com: 0.25
        inertia: 0.0021
        flexible: {youngs_modulus: 6.77e10, area_moment: 6.1728e-12,
                   linear_density: 0.2, modes: 1}   # or width/thickness/material_density
    passive_joints: [2]          # 1-based; at least one, and at least one joint stays active
    gravity: 9.8                 # m/s^2 along the downward vertical; 0 = horizontal plane
    torque_limits: [30, 0, 40]   # N m per joint (>= 0; 0 or .inf = unlimited; passive ignored)
    friction: [0, 0, 0]          # viscous coefficient per joint, N m s/rad (>= 0)

``com`` is the distance of the link's centre of mass from its own (proximal) joint and
``inertia`` the moment of inertia about the centre of mass, as in Lai 2011 section 1.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import yaml

from .errors import ParameterError


def _number(value: Any, name: str) -> float:
    if isinstance(value, str):
        # PyYAML (YAML 1.1) reads exponents without a dot or sign, like 6.77e10, as strings.
        try:
            value = float(value)
        except ValueError:
            raise ParameterError(f"{name} must be a number (got {value!r})") from None
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParameterError(f"{name} must be a number (got {value!r})")
    try:
        number = float(value)
    except OverflowError:   # an integer beyond the float range
        raise ParameterError(f"{name} must be finite (got an integer of "
                             f"{len(str(abs(value)))} digits)") from None
    if not math.isfinite(number):
        raise ParameterError(f"{name} must be finite (got {value!r})")
    return number


def _positive(value: Any, name: str) -> float:
    number = _number(value, name)
    if number <= 0.0:
        raise ParameterError(f"{name} must be > 0 (got {value!r})")
    return number


@dataclass(frozen=True)
class FlexibleLink:
    """Euler-Bernoulli beam data of a flexible link (Chen 2007 section 2 and Table 1).

    ``linear_density`` (kg/m) may be given directly, or through ``width`` * ``thickness`` *
    ``material_density``. ``area_moment`` defaults to ``width * thickness**3 / 12``.
    """

    youngs_modulus: float
    area_moment: float
    linear_density: float
    modes: int = 1
    width: float | None = None
    thickness: float | None = None

    @property
    def flexural_rigidity(self) -> float:
        """E I (N m^2)."""
        return self.youngs_modulus * self.area_moment

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], where: str) -> FlexibleLink:
        known = {"youngs_modulus", "area_moment", "linear_density", "modes", "width",
                 "thickness", "material_density"}
        unknown = sorted(set(data) - known, key=str)   # YAML keys may be numbers too
        if unknown:
            raise ParameterError(f"{where}: unknown key(s) {unknown}; allowed: {sorted(known)}")
        if "youngs_modulus" not in data:
            raise ParameterError(f"{where}.youngs_modulus is required (Pa, > 0)")
        width = _positive(data["width"], f"{where}.width") if "width" in data else None
        thickness = (_positive(data["thickness"], f"{where}.thickness")
                     if "thickness" in data else None)
        if "area_moment" in data:
            area_moment = _positive(data["area_moment"], f"{where}.area_moment")
        elif width is not None and thickness is not None:
            area_moment = width * thickness**3 / 12.0
        else:
            raise ParameterError(f"{where}.area_moment is required (m^4, > 0), "
                                 "or width and thickness")
        if "linear_density" in data:
            density = _positive(data["linear_density"], f"{where}.linear_density")
        elif width is not None and thickness is not None and "material_density" in data:
            density = width * thickness * _positive(data["material_density"],
                                                    f"{where}.material_density")
        else:
            raise ParameterError(f"{where}.linear_density is required (kg/m, > 0), "
                                 "or width, thickness and material_density")
        modes = data.get("modes", 1)
        if isinstance(modes, bool) or not isinstance(modes, int) or not 1 <= modes <= 10:
            raise ParameterError(f"{where}.modes must be an integer in [1, 10] (got {modes!r})")
        return cls(_positive(data["youngs_modulus"], f"{where}.youngs_modulus"), area_moment,
                   density, modes, width, thickness)


@dataclass(frozen=True)
class Link:
    """One rigid link: mass m, length l, centre-of-mass distance lc from its joint, inertia J."""

    mass: float
    length: float
    com: float
    inertia: float
    flexible: FlexibleLink | None = None

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], where: str) -> Link:
        if not isinstance(data, Mapping):
            raise ParameterError(f"{where} must be a mapping with mass, length, com, inertia")
        known = {"mass", "length", "com", "inertia", "flexible"}
        unknown = sorted(set(data) - known, key=str)
        if unknown:
            raise ParameterError(f"{where}: unknown key(s) {unknown}; allowed: {sorted(known)}")
        for key in ("mass", "length", "com", "inertia"):
            if key not in data:
                raise ParameterError(f"{where}.{key} is required")
        flexible = (FlexibleLink.from_mapping(data["flexible"], f"{where}.flexible")
                    if data.get("flexible") is not None else None)
        link = cls(_number(data["mass"], f"{where}.mass"),
                   _number(data["length"], f"{where}.length"),
                   _number(data["com"], f"{where}.com"),
                   _number(data["inertia"], f"{where}.inertia"), flexible)
        link.validate(where)
        return link

    def validate(self, where: str) -> None:
        _positive(self.mass, f"{where}.mass")
        _positive(self.length, f"{where}.length")
        _positive(self.inertia, f"{where}.inertia")
        com = _number(self.com, f"{where}.com")
        if not 0.0 <= com <= self.length:
            raise ParameterError(f"{where}.com must be in [0, length={self.length}] (got {com})")


@dataclass(frozen=True)
class ArmParameters:
    """Everything that defines an arm. Joints are numbered 1..N from the base."""

    links: tuple[Link, ...]
    passive_joints: tuple[int, ...]
    gravity: float = 9.8
    torque_limits: tuple[float, ...] | None = None
    friction: tuple[float, ...] | None = None
    name: str = "custom"
    description: str = ""
    extra: Mapping[str, Any] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        self.validate()

    @property
    def n(self) -> int:
        return len(self.links)

    def validate(self) -> None:
        """Raise ParameterError naming the first field that is out of range."""
        if len(self.links) < 1:
            raise ParameterError("links must hold at least one link")
        for i, link in enumerate(self.links):
            link.validate(f"links[{i}]")
        n = len(self.links)
        if len(self.passive_joints) < 1:
            raise ParameterError("passive_joints must name at least one joint (1-based)")
        for j in self.passive_joints:
            if isinstance(j, bool) or not isinstance(j, int) or not 1 <= j <= n:
                raise ParameterError(f"passive_joints entries must be integers in [1, {n}] "
                                     f"(got {j!r})")
        if len(set(self.passive_joints)) != len(self.passive_joints):
            raise ParameterError(f"passive_joints has duplicates ({list(self.passive_joints)})")
        if len(self.passive_joints) >= n:
            raise ParameterError(f"at least one joint must be active: passive_joints "
                                 f"{list(self.passive_joints)} covers all {n} joints")
        g = _number(self.gravity, "gravity")
        if g < 0.0:
            raise ParameterError(f"gravity must be >= 0 m/s^2 (got {g})")
        for key in ("torque_limits", "friction"):
            values = getattr(self, key)
            if values is None:
                continue
            if len(values) != n:
                raise ParameterError(f"{key} must have {n} entries, one per joint "
                                     f"(got {len(values)})")
            for i, v in enumerate(values):
                if isinstance(v, bool) or not isinstance(v, int | float) or math.isnan(v) or v < 0:
                    raise ParameterError(f"{key}[{i}] must be >= 0 (got {v!r})")
                if key == "friction" and not math.isfinite(v):
                    raise ParameterError(f"{key}[{i}] must be finite (got {v!r})")

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], default_name: str = "custom") -> ArmParameters:
        """Build from a parsed YAML document (schema in the module docstring)."""
        if not isinstance(data, Mapping):
            raise ParameterError("model document must be a mapping with a 'links' list")
        known = {"name", "description", "links", "passive_joints", "gravity",
                 "torque_limits", "friction"}
        if "links" not in data or not isinstance(data["links"], Sequence):
            raise ParameterError("links is required: a list of {mass, length, com, inertia}")
        if "passive_joints" not in data:
            raise ParameterError("passive_joints is required (1-based joint numbers)")
        links = tuple(Link.from_mapping(d, f"links[{i}]") for i, d in enumerate(data["links"]))
        passive = data["passive_joints"]
        if not isinstance(passive, Sequence) or isinstance(passive, str):
            raise ParameterError(f"passive_joints must be a list of integers (got {passive!r})")

        def floats(key: str) -> tuple[float, ...] | None:
            values = data.get(key)
            if values is None:
                return None
            if not isinstance(values, Sequence) or isinstance(values, str):
                raise ParameterError(f"{key} must be a list of numbers (got {values!r})")
            return tuple(_limit(v, f"{key}[{i}]") for i, v in enumerate(values))

        return cls(
            links=links,
            passive_joints=tuple(passive),
            gravity=_number(data.get("gravity", 9.8), "gravity"),
            torque_limits=floats("torque_limits"),
            friction=floats("friction"),
            name=str(data.get("name", default_name)),
            description=str(data.get("description", "")),
            extra={k: v for k, v in data.items() if k not in known},
        )

    @classmethod
    def from_yaml(cls, path: str | Path) -> ArmParameters:
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as exc:
            raise ParameterError(f"cannot read model file {str(path)!r}: {exc.strerror}") from exc
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise ParameterError(f"model file {str(path)!r} is not valid YAML: {exc}") from exc
        except RecursionError:   # PyYAML's parser recurses once per nesting level
            raise ParameterError(f"model file {str(path)!r} is not valid model YAML: nested "
                                 "too deeply") from None
        return cls.from_mapping(data, default_name=path.stem)

    def to_mapping(self) -> dict[str, Any]:
        """Inverse of from_mapping (round-trips through YAML)."""
        links = []
        for link in self.links:
            entry: dict[str, Any] = {"mass": link.mass, "length": link.length,
                                     "com": link.com, "inertia": link.inertia}
            if link.flexible is not None:
                f = link.flexible
                entry["flexible"] = {"youngs_modulus": f.youngs_modulus,
                                     "area_moment": f.area_moment,
                                     "linear_density": f.linear_density, "modes": f.modes}
            links.append(entry)
        out: dict[str, Any] = {"name": self.name, "description": self.description,
                               "links": links, "passive_joints": list(self.passive_joints),
                               "gravity": self.gravity}
        if self.torque_limits is not None:
            out["torque_limits"] = list(self.torque_limits)
        if self.friction is not None:
            out["friction"] = list(self.friction)
        return out

    def with_changes(self, **changes: Any) -> ArmParameters:
        """A validated copy with some fields replaced (``passive_joints=(3,)``, ``gravity=0``)."""
        return replace(self, **changes)

    def scaled(self, factor: float) -> ArmParameters:
        """Every mass and inertia multiplied by ``factor`` (plant-mismatch studies)."""
        _positive(factor, "scale factor")
        return replace(self, links=tuple(
            replace(k, mass=k.mass * factor, inertia=k.inertia * factor) for k in self.links))

    def with_setting(self, key: str, value: float) -> ArmParameters:
        """Set one numeric field by a dotted path: ``links.2.mass`` (1-based link), ``gravity``."""
        parts = key.split(".")
        if parts[0] == "gravity" and len(parts) == 1:
            return replace(self, gravity=value)
        if parts[0] == "links" and len(parts) == 3 and parts[1].isdigit():
            index = int(parts[1])
            if not 1 <= index <= self.n:
                raise ParameterError(f"{key}: link number must be in [1, {self.n}] (1-based)")
            if parts[2] not in ("mass", "length", "com", "inertia"):
                raise ParameterError(f"{key}: field must be mass, length, com or inertia")
            links = list(self.links)
            changes: dict[str, Any] = {parts[2]: float(value)}
            links[index - 1] = replace(links[index - 1], **changes)
            return replace(self, links=tuple(links))
        raise ParameterError(f"unknown model setting {key!r}: use gravity or "
                             "links.<1-based index>.<mass|length|com|inertia>")


def _limit(value: Any, name: str) -> float:
    if isinstance(value, str) and value.strip().lower() in (".inf", "inf"):
        return math.inf
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParameterError(f"{name} must be a number (got {value!r})")
    try:
        return float(value)
    except OverflowError:   # an integer beyond the float range
        raise ParameterError(f"{name} must be a number >= 0 or .inf (got an integer of "
                             f"{len(str(abs(value)))} digits)") from None
