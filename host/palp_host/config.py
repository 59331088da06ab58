"""Configuration as plain data: dataclasses loaded from TOML, validated once at the edge.

Every error names the offending key with its dotted path and the expected type, e.g.
``scenario.toml: [tissue.lumps.0] diameter_mm: expected a number, got 'big'``.
"""
from __future__ import annotations

import dataclasses
import math
import tomllib
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


class ConfigError(ValueError):
    """A configuration file or table is malformed; the message names the key."""


_NUMBER = (int, float)


def _type_name(tp: Any) -> str:
    if tp is float:
        return "a number"
    if tp is int:
        return "an integer"
    if tp is bool:
        return "true or false"
    if tp is str:
        return "a string"
    origin = typing.get_origin(tp)
    if origin in (list, tuple):
        return "an array"
    if dataclasses.is_dataclass(tp):
        return "a table"
    return str(tp)


def _convert(value: Any, tp: Any, where: str) -> Any:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return _convert(value, args[0], where)
    if tp is Any:
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, _NUMBER):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise ConfigError(f"{where}: expected a finite number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    if origin in (list, tuple):
        if not isinstance(value, list):
            raise ConfigError(f"{where}: expected an array, got {value!r}")
        (item_tp, *_rest) = typing.get_args(tp) or (Any,)
        out = [_convert(v, item_tp, f"{where}[{i}]") for i, v in enumerate(value)]
        return tuple(out) if origin is tuple else out
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected a table, got {value!r}")
        return from_dict(tp, value, where)
    raise ConfigError(f"{where}: unsupported field type {tp!r}")  # programming error, still named


def from_dict(cls: type, data: dict, where: str = "") -> Any:
    """Build dataclass ``cls`` from a TOML table, rejecting unknown keys and wrong types.

    ``where`` is the dotted path used in messages. A dataclass may define ``validate(self, where)``
    for range checks; it runs after conversion.
    """
    if not isinstance(data, dict):
        raise ConfigError(f"{where or 'top level'}: expected a table, got {data!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        prefix = f"[{where}] " if where else ""
        raise ConfigError(
            f"{prefix}unknown key {unknown[0]!r}; expected one of: {', '.join(sorted(fields))}"
        )
    kwargs = {}
    for name, f in fields.items():
        key = f"{where}.{name}" if where else name
        if name in data:
            kwargs[name] = _convert(data[name], hints[name], key)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(f"{key}: missing required key ({_type_name(hints[name])})")
    obj = cls(**kwargs)
    check = getattr(obj, "validate", None)
    if check is not None:
        check(where or cls.__name__)
    return obj


def load_toml(path: str | Path) -> dict:
    """Read a TOML file; a syntax error or a missing file becomes a ConfigError naming the file."""
    p = Path(path)
    try:
        with p.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"{p}: file not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML: {exc}") from None


def require_range(where: str, name: str, value: float, lo: float | None = None, hi: float | None = None):
    """Raise ConfigError unless lo <= value <= hi (either bound optional)."""
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        span = f"[{lo if lo is not None else '-inf'}, {hi if hi is not None else 'inf'}]"
        raise ConfigError(f"{where}.{name}: {value!r} is outside {span}")


# --------------------------------------------------------------------------- rig geometry


@dataclass(frozen=True)
class Geometry:
    platform_joints_mm: list[list[float]]
    base_joints_mm: list[list[float]]
    retracted_length_mm: float = 125.0
    stroke_mm: float = 50.0
    soft_margin_mm: float = 2.0

    def validate(self, where: str) -> None:
        for name in ("platform_joints_mm", "base_joints_mm"):
            pts = getattr(self, name)
            if len(pts) != 6 or any(len(p) != 3 for p in pts):
                raise ConfigError(f"{where}.{name}: expected 6 points of [x, y, z] mm")
        require_range(where, "stroke_mm", self.stroke_mm, 1.0, 500.0)
        require_range(where, "soft_margin_mm", self.soft_margin_mm, 0.0, self.stroke_mm / 4)


@dataclass(frozen=True)
class Cylinder:
    bore_mm: float = 9.3
    rod_mm: float = 3.0

    def validate(self, where: str) -> None:
        require_range(where, "bore_mm", self.bore_mm, 1.0, 200.0)
        require_range(where, "rod_mm", self.rod_mm, 0.0, self.bore_mm * 0.9)

    @property
    def head_area_mm2(self) -> float:
        """A1, the head-side (cap) piston area."""
        return math.pi * self.bore_mm**2 / 4.0

    @property
    def rod_area_mm2(self) -> float:
        """A2, the rod-side annulus area."""
        return math.pi * (self.bore_mm**2 - self.rod_mm**2) / 4.0


@dataclass(frozen=True)
class Sensors:
    encoder_mm_per_count: float = 0.01
    pressure_full_scale_kpa: float = 500.0
    pressure_bits: int = 12
    valve_bits: int = 12
    ft_force_n_per_count: float = 0.001
    ft_torque_nmm_per_count: float = 0.1


@dataclass(frozen=True)
class RigConfig:
    """The rig as both palp-host and the plant see it (docs/ARCHITECTURE.md)."""

    geometry: Geometry
    cylinder: Cylinder = field(default_factory=Cylinder)
    sensors: Sensors = field(default_factory=Sensors)

    @property
    def base_mm(self) -> np.ndarray:
        """(6, 3) base joint positions, world frame, mm."""
        return np.asarray(self.geometry.base_joints_mm, dtype=float)

    @property
    def platform_mm(self) -> np.ndarray:
        """(6, 3) platform joint positions, platform frame, mm."""
        return np.asarray(self.geometry.platform_joints_mm, dtype=float)


def load_rig(path: str | Path | None = None) -> RigConfig:
    """Load the rig geometry; ``None`` loads the shipped ``data/rig/default.toml``."""
    if path is None:
        import palp_data

        path = palp_data.path("rig", "default.toml")
    data = load_toml(path)
    try:
        return from_dict(RigConfig, data)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
