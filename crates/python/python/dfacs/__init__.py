"""dfacs: the LISA drag-free and attitude control closed loop in Python.

Scenarios (validated TOML, edited through the library's one edit path),
the control schemes for any opening angle, the discrete closed loop (its
state space, eigenvalues, margins and frequency responses), exact noise
budgets, the experiments E1-E8, the regime map and the premise figures
(reports with the Rust reports' fields, optionally writing the CLI's
files), Monte Carlo campaigns (records as named columns, a pandas
DataFrame), MCAP logs and their spectra (Welch, LPSD), as numpy arrays
(float64 and complex128, C-contiguous), from the
same Rust library as the ``dfacs`` command line: the same numbers to the
last bit. SI units throughout; names say the unit (``freq_hz``, ``dt_s``).

    >>> import dfacs
    >>> s = dfacs.Scenario.nominal().with_overrides({"spacecraft.mass_kg": 600.0})
    >>> b = dfacs.budget(s, "F_y1", scheme="simple")
    >>> b.total_asd.shape == b.freq_hz.shape
    True

Long calls release the GIL; Ctrl-C stops them (KeyboardInterrupt); the
campaigns and the time-domain experiments take ``progress=callable(done,
total)``. Every failure is a :class:`dfacs.Error`.
"""

from ._errors import Error, ScenarioError, SettingError, UnstableLoopError
from ._experiments import (
    control_performance,
    crosstalk,
    estimator_run,
    force_injection,
    guidance,
    jitter_requirement,
    opening_angle,
    regime,
    torque_injection,
)
from ._native import (
    Budget,
    Campaign,
    ClosedLoop,
    Decade,
    FieldAsd,
    Log,
    LoopMargins,
    Model,
    Scenario,
    Scheme,
    SourceShare,
    Spectrum,
    budget,
    keys,
    log_asd,
    lpsd,
    montecarlo,
    premises,
    read_log,
    run_experiment,
    run_regime,
    scheme,
    thrust_share,
    welch,
)
from ._report import Report

__all__ = [
    "Budget",
    "Campaign",
    "ClosedLoop",
    "Decade",
    "Error",
    "FieldAsd",
    "Log",
    "LoopMargins",
    "Model",
    "Report",
    "Scenario",
    "ScenarioError",
    "Scheme",
    "SettingError",
    "SourceShare",
    "Spectrum",
    "UnstableLoopError",
    "budget",
    "control_performance",
    "crosstalk",
    "estimator_run",
    "force_injection",
    "guidance",
    "jitter_requirement",
    "keys",
    "log_asd",
    "lpsd",
    "montecarlo",
    "opening_angle",
    "premises",
    "read_log",
    "regime",
    "run_experiment",
    "run_regime",
    "scheme",
    "thrust_share",
    "torque_injection",
    "welch",
]
