"""The paper's experiments E1-E8 and the regime map, as calls returning
:class:`dfacs.Report` objects (the Rust reports' fields).

Every physical setting (run length, seed, sines, geometry) is the
scenario's: ``duration_s=`` and ``seed=`` are the same scenario edits as
the CLI's ``--duration-s`` and ``--seed`` (so the files and the report's
``scenario.overrides`` record them); anything else goes through
``scenario.with_overrides``. With ``out=`` the run writes exactly the
files of the subcommand of the same name into that folder; without it,
nothing is written. Long runs release the GIL, stop on Ctrl-C
(KeyboardInterrupt; the files written so far are finished marked
interrupted) and call ``progress(done, total)`` (loop steps) from the
calling thread at most four times a second.
"""

from os import PathLike
from typing import Callable, Optional, Sequence, Tuple, Union

from . import _native
from ._report import Report

__all__ = [
    "control_performance",
    "crosstalk",
    "estimator_run",
    "force_injection",
    "guidance",
    "jitter_requirement",
    "opening_angle",
    "regime",
    "torque_injection",
]

_Path = Union[str, "PathLike[str]"]
_Progress = Optional[Callable[[int, int], object]]
_Schemes = Optional[Union[str, Sequence[str]]]


def _edited(scenario, duration_key, duration_s, seed):
    edits = {}
    if seed is not None:
        edits["simulation.seed"] = int(seed)
    if duration_s is not None:
        # A float, as --duration-s writes it (1000.0, not 1000).
        edits[duration_key] = float(duration_s)
    if not edits:
        return scenario
    return scenario.with_overrides(edits, origin="duration_s/seed argument")


def _sines(name, table, scenario, out, schemes, threads, log_rate_hz, log_compression, overwrite,
           duration_s, seed, progress):
    s = _edited(scenario, f"{table}.duration_s", duration_s, seed)
    return Report(_native.run_experiment(
        name, s, out=out, schemes=schemes, threads=threads, log_rate_hz=log_rate_hz,
        log_compression=log_compression, overwrite=overwrite, progress=progress))


def force_injection(scenario, *, out: Optional[_Path] = None, schemes: _Schemes = None,
                    threads: Optional[int] = None, log_rate_hz: Optional[float] = None,
                    log_compression: str = "zstd", overwrite: bool = False,
                    duration_s: Optional[float] = None, seed: Optional[int] = None,
                    progress: _Progress = None) -> Report:
    """E1 (``dfacs force-injection``): sines of force on the S/C
    (``[experiments.force_injection]``); the suspension commands of each
    scheme. A ``SineReport``: ``schemes[<scheme>].outputs[<output>]`` with
    ``injections`` (each line's amplitude, analytic amplitude in the
    output's unit, peak_to_floor), floor RMS; ``asd`` the spectra of
    asd.csv (``freq_hz``, Hz; ``columns``, unit/sqrt(Hz)). ``duration_s``
    (s) is the analysed length; ``log_rate_hz`` (Hz) the MCAP logs' rate."""
    return _sines("force-injection", "experiments.force_injection", scenario, out, schemes,
                  threads, log_rate_hz, log_compression, overwrite, duration_s, seed, progress)


def torque_injection(scenario, *, out: Optional[_Path] = None, schemes: _Schemes = None,
                     threads: Optional[int] = None, log_rate_hz: Optional[float] = None,
                     log_compression: str = "zstd", overwrite: bool = False,
                     duration_s: Optional[float] = None, seed: Optional[int] = None,
                     progress: _Progress = None) -> Report:
    """E2 (``dfacs torque-injection``): sines of torque on the S/C. A ``SineReport`` (see
    :func:`force_injection`)."""
    return _sines("torque-injection", "experiments.torque_injection", scenario, out, schemes,
                  threads, log_rate_hz, log_compression, overwrite, duration_s, seed, progress)


def guidance(scenario, *, out: Optional[_Path] = None, schemes: _Schemes = None,
             threads: Optional[int] = None, log_rate_hz: Optional[float] = None,
             log_compression: str = "zstd", overwrite: bool = False,
             duration_s: Optional[float] = None, seed: Optional[int] = None,
             progress: _Progress = None) -> Report:
    """E3 (``dfacs guidance``): attitude-guidance sines the TMs must follow. A
    ``SineReport`` (see :func:`force_injection`)."""
    return _sines("guidance", "experiments.guidance", scenario, out, schemes, threads,
                  log_rate_hz, log_compression, overwrite, duration_s, seed, progress)


def control_performance(scenario, *, out: Optional[_Path] = None, schemes: _Schemes = None,
                        threads: Optional[int] = None, log_rate_hz: Optional[float] = None,
                        log_compression: str = "zstd", overwrite: bool = False,
                        duration_s: Optional[float] = None, seed: Optional[int] = None,
                        progress: _Progress = None) -> Report:
    """E4 (``dfacs control-performance``): TM-to-S/C jitter of the simple and
    optimal schemes (the torque-injection sines). A ``SineReport``."""
    return _sines("control-performance", "experiments.torque_injection", scenario, out, schemes,
                  threads, log_rate_hz, log_compression, overwrite, duration_s, seed, progress)


def jitter_requirement(scenario, *, out: Optional[_Path] = None, scheme: Optional[str] = None,
                       threads: Optional[int] = None, overwrite: bool = False,
                       duration_s: Optional[float] = None, seed: Optional[int] = None,
                       progress: _Progress = None) -> Report:
    """E5 (``dfacs jitter-requirement``): S/C jitter against the requirement,
    exact budget and a noise run of ``duration_s`` s (``simulation.duration_s``).
    A ``JitterReport``: ``at_20_mhz[<case>]`` (jitter ASD and requirement at
    20 mHz, m/sqrt(Hz) or rad/sqrt(Hz)), ``calibration``, ``requirement``."""
    s = _edited(scenario, "simulation.duration_s", duration_s, seed)
    return Report(_native.run_experiment(
        "jitter-requirement", s, out=out, schemes=scheme, threads=threads, overwrite=overwrite,
        progress=progress))


def crosstalk(scenario, *, out: Optional[_Path] = None, schemes: _Schemes = None,
              threads: Optional[int] = None, points: int = 400, overwrite: bool = False) -> Report:
    """E6 (``dfacs crosstalk``): actuation cross-talk into the TM x axes, open
    and closed loop, on ``points`` log-spaced frequencies (1e-4 Hz to 0.45 fs).
    A ``CrosstalkReport``: ``schemes[<scheme>][<tm>]`` (open loop: maxima over
    ``band_hz`` as fractions of the TM acceleration requirement),
    ``closed_loop[<scheme>][<tm>][<noise case>]``, ``coefficients``."""
    return Report(_native.run_experiment(
        "crosstalk", scenario, out=out, schemes=schemes, threads=threads, points=points,
        overwrite=overwrite))


def estimator_run(scenario, *, out: Optional[_Path] = None, scheme: Optional[str] = None,
                  log_rate_hz: Optional[float] = None, log_compression: str = "zstd",
                  overwrite: bool = False, duration_s: Optional[float] = None,
                  seed: Optional[int] = None, progress: _Progress = None) -> Report:
    """E7 (``dfacs estimator-run``): the differential-acceleration estimator
    on a 0.1 pN sine (``[experiments.estimator]``, ``duration_s`` s). An
    ``EstimatorReport``: ``amplitude_ratio``, ``tracking_limit_hz`` (Hz),
    ``noise_over_requirement``, per-TM figures."""
    s = _edited(scenario, "experiments.estimator.duration_s", duration_s, seed)
    return Report(_native.run_experiment(
        "estimator-run", s, out=out, schemes=scheme, log_rate_hz=log_rate_hz,
        log_compression=log_compression, overwrite=overwrite, progress=progress))


def opening_angle(scenario, *, out: Optional[_Path] = None, overwrite: bool = False) -> Report:
    """E8 (``dfacs opening-angle``): the scheme built for the design angle on
    plants at other opening angles (``[experiments.opening_angle]``). An
    ``OpeningAngleReport``: ``rows`` (per plant angle, deg, the isolation
    residual, dimensionless)."""
    return Report(_native.run_experiment("opening-angle", scenario, out=out, overwrite=overwrite))


def regime(scenario, *, points: int = 20, mass_kg: Tuple[float, float] = (200.0, 5000.0),
           crossover_hz: Tuple[float, float] = (0.02, 1.0), marks: Sequence = (),
           threads: Optional[int] = None, out: Optional[_Path] = None,
           overwrite: bool = False) -> Report:
    """The regime map (``dfacs regime``): where isolation pays, over S/C mass
    (``mass_kg`` range, kg) and loop crossover (``crossover_hz`` range, Hz), a
    ``points`` x ``points`` log grid; ``marks`` (Scenarios) marked at their own
    mass and crossover. A ``RegimeReport``: ``masses_kg``, ``crossovers_hz``,
    ``points`` (``points[i * n + j]`` at mass i, crossover j: ``floor_ratio``,
    ``jitter_share``, ``thrust_share`` per ``outputs``, ...), ``marks``, the
    share-0.5 contours (Hz per mass, NaN off the grid)."""
    return Report(_native.run_regime(
        scenario, points=points, mass_kg=tuple(mass_kg), crossover_hz=tuple(crossover_hz),
        marks=list(marks), threads=threads, out=out, overwrite=overwrite))
