"""dfacs: the LISA drag-free and attitude control closed loop in Python.

Scenarios (validated TOML, edited through the library's one edit path),
the control schemes for any opening angle, the discrete closed loop (its
state space, eigenvalues, margins and frequency responses), exact noise
budgets and Monte Carlo campaigns (records as named columns), as numpy arrays (float64 and complex128, C-contiguous), from the
same Rust library as the ``dfacs`` command line: the same numbers to the
last bit. SI units throughout; names say the unit (``freq_hz``, ``dt_s``).

    >>> import dfacs
    >>> s = dfacs.Scenario.nominal().with_overrides({"spacecraft.mass_kg": 600.0})
    >>> b = dfacs.budget(s, "F_y1", scheme="simple")
    >>> b.total_asd.shape == b.freq_hz.shape
    True

Long calls release the GIL. Every failure is a :class:`dfacs.Error`.
"""

from ._errors import Error, ScenarioError, SettingError, UnstableLoopError
from ._native import (
    Budget,
    Campaign,
    ClosedLoop,
    Decade,
    LoopMargins,
    Model,
    Scenario,
    Scheme,
    budget,
    keys,
    montecarlo,
    scheme,
)

__all__ = [
    "Budget",
    "Campaign",
    "ClosedLoop",
    "Decade",
    "Error",
    "LoopMargins",
    "Model",
    "Scenario",
    "ScenarioError",
    "Scheme",
    "SettingError",
    "UnstableLoopError",
    "budget",
    "keys",
    "montecarlo",
    "scheme",
]
