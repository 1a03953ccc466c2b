"""Report: a Rust report of dfacs (an experiment's, the regime map's) in Python.

Its attributes are the Rust report's fields, named as in the Rust struct
and in ``summary.json`` (which is the report's serialisation): nested
structs are Reports, maps keyed by a scheme, output, axis or test mass
(``schemes["optimal"]``, ``outputs["F_y1"]``) are Reports indexed by that
name, lists of numbers are float64 numpy arrays, enums are their names as
strings (``status == "complete"``). Numbers are the report's f64 values
bit for bit; SI units, as the field names say (``freq_hz``, ``duration_s``).
A NaN number is None (JSON has no NaN) except inside arrays, where it is
NaN; an optional field the report does not have is absent (``get`` returns
None).
"""

from collections.abc import Mapping
from typing import Any, Iterator

__all__ = ["Report"]


def _wrap(value: Any, kind: str) -> Any:
    if isinstance(value, dict):
        return Report(value, kind)
    if isinstance(value, list):
        return [_wrap(v, kind) for v in value]
    return value


def _plain(value: Any) -> Any:
    if isinstance(value, Report):
        return {k: _plain(v) for k, v in value._data.items()}
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_plain(v) for v in value]
    return value


class Report(Mapping):
    """A dfacs report: attribute access to the Rust report's fields, and
    item access by name (``report.schemes["optimal"].outputs["F_y1"]``).
    ``type`` is the Rust type's name (``SineReport``, ``JitterReport``,
    ``CrosstalkReport``, ``EstimatorReport``, ``OpeningAngleReport``,
    ``RegimeReport``; ``Report`` for the parts)."""

    __slots__ = ("_data", "_type")

    def __init__(self, data: dict, kind: str = "Report") -> None:
        object.__setattr__(self, "_data", {k: v for k, v in data.items() if k != "__type__"})
        object.__setattr__(self, "_type", data.get("__type__", kind))

    @property
    def type(self) -> str:
        """The Rust type's name."""
        return self._type

    def __getattr__(self, name: str) -> Any:
        data = object.__getattribute__(self, "_data")
        if name in data:
            return _wrap(data[name], "Report")
        raise AttributeError(
            f"{object.__getattribute__(self, '_type')} has no field {name!r}; its fields: {', '.join(data)}"
        )

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("a Report is read-only")

    def __getitem__(self, key: str) -> Any:
        try:
            return _wrap(self._data[key], "Report")
        except KeyError:
            raise KeyError(f"{key!r}: not in this {self._type}; it has {', '.join(self._data)}") from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __dir__(self) -> list:
        return sorted(set(self._data) | {"type", "to_dict", "get", "keys", "items", "values"})

    def to_dict(self) -> dict:
        """The report as plain dicts, lists, numbers, str and arrays."""
        return _plain(self)

    def __repr__(self) -> str:
        fields = ", ".join(self._data)
        return f"{self._type}({fields})"
