"""Type stubs of dfacs._native, the Rust extension of dfacs (units in the names)."""

from os import PathLike
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

_Names = Union[str, Sequence[str]]
_Floats = Union[float, Sequence[float], npt.NDArray[np.float64]]

class Scenario:
    """A validated scenario: every physical parameter of a run, in SI units. Immutable."""

    @staticmethod
    def nominal() -> "Scenario":
        """The embedded nominal LISA scenario."""
    @staticmethod
    def load(path: Union[str, "PathLike[str]"]) -> "Scenario":
        """Reads, parses and validates a scenario file (TOML); ScenarioError names the file."""
    @staticmethod
    def from_toml(text: str, source: str = "<string>") -> "Scenario":
        """Parses and validates scenario text; errors name `source`."""
    def with_overrides(self, edits: Dict[str, Any], origin: Optional[str] = None) -> "Scenario":
        """The scenario with each `key = value` of `edits` applied and validated (as `--set`)."""
    def get(self, key: str) -> Any:
        """The value a run uses for `key` (dotted path, optional `[i]`), in its SI unit."""
    def to_toml(self) -> str:
        """The scenario file's text (the edited file for an edited scenario)."""
    def canonical_toml(self) -> str:
        """The canonical form the hash is of."""
    @property
    def hash(self) -> str:
        """`fnv1a64:<16 hex digits>`, as in every summary.json."""
    @property
    def name(self) -> str: ...
    @property
    def source(self) -> str: ...
    @property
    def overrides(self) -> List[str]:
        """The edits applied so far, as `key = value`."""
    def __eq__(self, other: object) -> bool: ...
    def __hash__(self) -> int: ...

def keys() -> List[Tuple[str, str, str]]:
    """Every scenario key: (dotted path, SI unit, type)."""

class Scheme:
    """A control scheme: 18 commands (rows) x 21 sensor channels (columns)."""

    kind: str
    opening_angle_deg: float
    matrix: npt.NDArray[np.float64]
    rows: List[str]
    cols: List[str]

def scheme(
    kind: str = "optimal",
    scenario: Optional[Scenario] = None,
    opening_angle_deg: Optional[float] = None,
) -> Scheme:
    """The scheme `kind` built for the scenario's geometry, at `opening_angle_deg` (deg) if given."""

class Model:
    """The discrete state space x[n+1] = A x[n] + B w[n], y[n] = C x[n] + D w[n]."""

    a: npt.NDArray[np.float64]
    b: npt.NDArray[np.float64]
    c: npt.NDArray[np.float64]
    d: npt.NDArray[np.float64]
    dt_s: float
    states: List[str]
    inputs: List[str]
    outputs: List[str]

class LoopMargins:
    """One loop's margins with every other loop closed."""

    command: str
    group: str
    crossover_hz: float
    phase_margin_deg: float
    gain_margin_db: float
    lower_gain_margin_db: float

class ClosedLoop:
    """The discrete closed loop of a scenario under a scheme (checked stable)."""

    def __init__(self, scenario: Scenario, scheme: str = "optimal") -> None:
        """Raises UnstableLoopError with the worst eigenvalue if it is not stable."""
    @property
    def scheme(self) -> str: ...
    @property
    def dt_s(self) -> float:
        """Sample period, s."""
    @property
    def inputs(self) -> List[str]: ...
    @property
    def outputs(self) -> List[str]: ...
    @property
    def states(self) -> List[str]: ...
    def model(self) -> Model: ...
    def eigenvalues(self) -> npt.NDArray[np.complex128]: ...
    def worst_eigenvalue(self) -> complex: ...
    def margins(self, f_min_hz: float = 1e-5, points_per_decade: int = 200) -> List[LoopMargins]: ...
    def frequency_response(
        self,
        inputs: _Names,
        outputs: _Names,
        freq_hz: _Floats,
        threads: Optional[int] = None,
    ) -> npt.NDArray[np.complex128]:
        """Complex response, shape (frequencies, outputs, inputs), output unit per input unit."""
    def simulate(
        self,
        outputs: _Names,
        steps: int,
        realizations: int = 1,
        noise: bool = True,
        seed: Optional[int] = None,
        degraded: bool = False,
        inputs: Optional[Dict[str, npt.ArrayLike]] = None,
    ) -> Dict[str, npt.NDArray[np.float64]]:
        """Steps from rest (t = dt_s * arange(steps)): each output, shape (realizations, steps)."""

class Decade:
    """The source that dominates one decade of a budget."""

    freq_min_hz: float
    freq_max_hz: float
    dominant: str
    fraction_of_power: float
    rms: float

class Budget:
    """An exact noise budget of one output: each source's contribution at each frequency."""

    @property
    def output(self) -> str: ...
    @property
    def unit(self) -> str:
        """SI unit of the output (ASDs are in unit/sqrt(Hz))."""
    @property
    def asd_unit(self) -> str: ...
    @property
    def scheme(self) -> str: ...
    @property
    def degraded(self) -> bool: ...
    @property
    def freq_min_hz(self) -> float: ...
    @property
    def freq_max_hz(self) -> float: ...
    @property
    def rms(self) -> float:
        """RMS over the whole band, in `unit`."""
    @property
    def freq_hz(self) -> npt.NDArray[np.float64]: ...
    @property
    def total_asd(self) -> npt.NDArray[np.float64]:
        """Total ASD, unit/sqrt(Hz)."""
    @property
    def sources(self) -> List[str]: ...
    @property
    def contributions(self) -> npt.NDArray[np.float64]:
        """Each source's ASD, unit/sqrt(Hz), shape (frequencies, sources)."""
    @property
    def psd(self) -> npt.NDArray[np.float64]:
        """Each source's PSD, unit^2/Hz, shape (frequencies, sources)."""
    @property
    def decades(self) -> List[Decade]: ...
    def source_asd(self, name: str) -> npt.NDArray[np.float64]: ...
    def band_rms(self, lo_hz: float, hi_hz: float) -> float: ...

def budget(
    scenario: Scenario,
    output: str,
    scheme: str = "optimal",
    degraded: bool = False,
    freq_min_hz: Optional[float] = None,
    freq_max_hz: Optional[float] = None,
    points: int = 400,
    threads: Optional[int] = None,
) -> Budget:
    """The exact closed-loop noise budget of `output` (what `dfacs budget` writes)."""

class Campaign:
    """A Monte Carlo campaign's records in memory, in realisation-index order."""

    @property
    def index(self) -> npt.NDArray[np.int64]: ...
    @property
    def ok(self) -> npt.NDArray[np.bool_]: ...
    @property
    def failures(self) -> List[Tuple[int, str]]:
        """(index, reason) of each failed realisation."""
    @property
    def metric_names(self) -> List[str]: ...
    @property
    def param_names(self) -> List[str]: ...
    def metric(self, name: str) -> npt.NDArray[np.float64]:
        """The metric of each realisation (NaN where it failed)."""
    def metric_unit(self, name: str) -> Optional[str]: ...
    def param(self, path: str) -> npt.NDArray[np.float64]:
        """The applied value of a dispersed key, in its SI unit (NaN where not applied)."""
    def columns(self) -> Dict[str, npt.NDArray[Any]]:
        """`index`, `param__<path>`, `metric__<name>`: realizations.csv's numeric columns."""
    def summary(self) -> Optional[Dict[str, Any]]:
        """What summary.json holds (quantiles per metric, the dispersions)."""
    def __len__(self) -> int: ...

def montecarlo(
    scenario: Scenario,
    realizations: int,
    seed: Optional[int] = None,
    shard: Optional[Tuple[int, int]] = None,
    threads: Optional[int] = None,
) -> Campaign:
    """The campaign of the scenario's [montecarlo] section, in memory (what `dfacs montecarlo` runs)."""

