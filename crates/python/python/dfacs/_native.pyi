"""Type stubs of dfacs._native, the Rust extension of dfacs (units in the names)."""

from os import PathLike
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

_Names = Union[str, Sequence[str]]
_Floats = Union[float, Sequence[float], npt.NDArray[np.float64]]
_Path = Union[str, "PathLike[str]"]
_Progress = Optional[Callable[[int, int], object]]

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
    def to_pandas(self) -> Any:
        """A pandas DataFrame of realizations.csv's columns, in its order (needs pandas)."""
    def __len__(self) -> int: ...

def montecarlo(
    scenario: Scenario,
    realizations: int,
    seed: Optional[int] = None,
    shard: Optional[Tuple[int, int]] = None,
    threads: Optional[int] = None,
    progress: _Progress = None,
) -> Campaign:
    """The campaign of the scenario's [montecarlo] section, in memory (what `dfacs montecarlo` runs).

    `progress(done, total)` (realisations) is called from the calling thread,
    at most four times a second, and once at the end."""

def run_experiment(
    name: str,
    scenario: Scenario,
    out: Optional[_Path] = None,
    schemes: Optional[_Names] = None,
    threads: Optional[int] = None,
    log_rate_hz: Optional[float] = None,
    log_compression: str = "zstd",
    overwrite: bool = False,
    points: Optional[int] = None,
    progress: _Progress = None,
) -> Dict[str, Any]:
    """The experiment `name` (`force-injection`, ..., `opening-angle`): its report's fields.

    What `dfacs <name>` runs; with `out` (a folder) its files. `log_rate_hz`:
    Hz; `progress(done, total)`: loop steps. dfacs.force_injection etc. wrap it
    in a dfacs.Report."""

def run_regime(
    scenario: Scenario,
    points: int = 20,
    mass_kg: Tuple[float, float] = (200.0, 5000.0),
    crossover_hz: Tuple[float, float] = (0.02, 1.0),
    marks: Sequence[Scenario] = (),
    threads: Optional[int] = None,
    out: Optional[_Path] = None,
    overwrite: bool = False,
) -> Dict[str, Any]:
    """The regime map's fields (what `dfacs regime` computes): mass in kg, crossover in Hz."""

class SourceShare:
    """Who sets a closed-loop output's power in a band (a premise figure)."""

    output: str
    band_hz: Tuple[float, float]
    power: float
    """Band power, unit^2 (at one frequency: PSD, unit^2/Hz)."""
    thrust: float
    """Fraction from the thrust channels (0..1)."""
    own_loop: float
    """Fraction from the output's own suspension loop (NaN for no suspension command)."""
    jitter: float
    """S/C-jitter share, 1 - own_loop."""
    dominant: Optional[str]
    dominant_share: float
    def describe(self) -> str:
        """`F_y1 jitter 0.10, thrust 0.10 (y1_grs 0.90)`."""

def thrust_share(
    scenario: Scenario,
    outputs: _Names,
    band_hz: Tuple[float, float],
    scheme: str = "simple",
    degraded: bool = True,
) -> List[SourceShare]:
    """The premise figures of `outputs` over `band_hz` (Hz) under `scheme`."""

def premises(scenario: Scenario) -> Dict[str, List[SourceShare]]:
    """`dfacs reproduce`'s premises: `e1_floor` (F_y1, F_z2, 1-100 mHz), `e2_floor` (N_y2, N_z1, 15-25 mHz)."""

class Log:
    """One topic of a dfacs MCAP log in numpy (every CRC checked on reading)."""

    path: str
    topic: str
    metadata: Dict[str, str]
    """The `dfacs` metadata record (experiment, scheme, seed, status, settling_s, ...)."""
    channel_metadata: Dict[str, str]
    """The channel's metadata (`unit.<field>`)."""
    @property
    def time_s(self) -> npt.NDArray[np.float64]:
        """Simulation time of each sample, s."""
    @property
    def time_ns(self) -> npt.NDArray[np.uint64]:
        """Log time of each sample, ns (exact)."""
    @property
    def fields(self) -> Dict[str, npt.NDArray[np.float64]]:
        """Every numeric field, in its unit (`units`)."""
    @property
    def field_names(self) -> List[str]: ...
    @property
    def units(self) -> Dict[str, str]:
        """Each field's SI unit (`N`, `N m`, `m`, `rad`), from the channel metadata."""
    @property
    def settling_s(self) -> Optional[float]:
        """The start transient left out of the run's spectra, s."""
    @property
    def settling(self) -> npt.NDArray[np.bool_]:
        """True for each sample before settling_s."""
    @property
    def status(self) -> str:
        """`complete`, `interrupted` or `unknown`."""
    def __getitem__(self, field: str) -> npt.NDArray[np.float64]: ...
    def __len__(self) -> int: ...

def read_log(path: _Path, topic: str) -> Log:
    """Every numeric field of `topic` (`/dfacs/commands`, ...) of a dfacs MCAP log."""

class FieldAsd:
    """The ASD of one field of a log, as `dfacs asd` writes it."""

    freq_hz: npt.NDArray[np.float64]
    """Frequencies, Hz (no zero bin)."""
    asd: npt.NDArray[np.float64]
    """One-sided ASD, the field's unit/sqrt(Hz)."""
    samples: int
    rate_hz: float
    start_s: float
    settling_skipped_s: Optional[float]
    status: str

def log_asd(
    path: _Path,
    topic: str,
    field: str,
    method: str = "welch",
    include_settling: bool = False,
) -> FieldAsd:
    """What `dfacs asd` computes (`method` welch or lpsd; settling left out unless asked)."""

class Spectrum:
    """A one-sided spectral estimate."""

    freq_hz: npt.NDArray[np.float64]
    """Hz, from 0."""
    asd: npt.NDArray[np.float64]
    """unit/sqrt(Hz)."""
    psd: npt.NDArray[np.float64]
    """unit^2/Hz."""
    dof: npt.NDArray[np.float64]
    method: str

def welch(x: npt.ArrayLike, fs_hz: float, segment_len: int, window: str = "hann") -> Spectrum:
    """Welch estimate, `segment_len`-sample segments, the window's overlap, mean detrend; fs_hz in Hz."""

def lpsd(x: npt.ArrayLike, fs_hz: float, window: str = "hann") -> Spectrum:
    """LPSD estimate (log-spaced frequencies), the library's defaults; fs_hz in Hz."""

