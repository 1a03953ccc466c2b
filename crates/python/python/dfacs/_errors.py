"""The exceptions of dfacs: every failure of a dfacs call is a `dfacs.Error`.

The native module raises these with the fields of the library's error set
as attributes (None where the error has none).
"""

from typing import Optional

__all__ = ["Error", "ScenarioError", "SettingError", "UnstableLoopError"]


class Error(Exception):
    """Base of every dfacs exception (also an internal error, which is a bug)."""


class ScenarioError(Error, ValueError):
    """A scenario that could not be read, parsed, edited or validated.

    Attributes:
        kind: what kind of error: ``io``, ``syntax``, ``unknown_key``,
            ``missing_key``, ``wrong_type``, ``out_of_range``,
            ``inconsistent`` or ``invalid_path``.
        file: the file, as given (the source of an edited scenario).
        key: the dotted key path (``geometry.opening_angle_deg``), or None.
        value: the refused value as the message shows it, or None.
        line: the 1-based line in the file, where known.
        origin: who set the refused value, for an edit.
        expected: what was expected (``expected 50..70 deg``).
    """

    kind: str = ""
    file: str = ""
    key: Optional[str] = None
    value: Optional[str] = None
    line: Optional[int] = None
    origin: Optional[str] = None
    expected: str = ""


class SettingError(Error, ValueError):
    """An argument of a call refused (a frequency grid, a scheme name, a signal).

    Attributes:
        field: the argument's name (``freq_hz``, ``scheme``, ``points``, ``outputs``).
        value: the refused value as shown, or None.
    """

    field: str = ""
    value: Optional[str] = None


class UnstableLoopError(Error):
    """A closed loop with an eigenvalue on or outside the unit circle.

    Attributes:
        eigenvalue: the worst eigenvalue (complex, z-plane).
        magnitude: its modulus |z| (>= 1 - 1e-10).
        freq_hz: its frequency, |arg z| / (2 pi dt), Hz.
        group: the loop group whose controller states dominate it
            (``attitude``, ``drag-free``, ``suspension``).
        scheme: the scheme of the loop.
    """

    eigenvalue: complex = 0j
    magnitude: float = 0.0
    freq_hz: float = 0.0
    group: str = ""
    scheme: str = ""
