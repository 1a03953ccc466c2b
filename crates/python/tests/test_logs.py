"""A dfacs MCAP log read into numpy, and its spectra: `dfacs asd`'s CSV to
the last bit, the units the GUIDE gives, the Welch and LPSD estimators the
CLI uses."""

import os
import re

import numpy as np
import pytest

import dfacs

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))


@pytest.fixture(scope="module")
def log_path(tmp_path_factory):
    """E1's simple-scheme log: 1000 s analysed after the settling, 1 Hz."""
    out = tmp_path_factory.mktemp("log") / "e1"
    dfacs.force_injection(dfacs.Scenario.nominal(), duration_s=1000, schemes="simple", out=out)
    return out / "simple.mcap"


def read_csv(path):
    with open(path) as f:
        assert f.readline() == "freq_hz,asd\n"
        return np.array([[float(v) for v in line.split(",")] for line in f])


@pytest.mark.parametrize("method", ["welch", "lpsd"])
def test_the_asd_of_a_log_is_the_cli_asd_to_the_last_bit(cli, log_path, tmp_path, method):
    csv = tmp_path / "asd.csv"
    cli("asd", str(log_path), "--topic", "/dfacs/commands", "--field", "F_y1", "--method", method,
        "--out", str(csv))
    table = read_csv(csv)
    s = dfacs.log_asd(log_path, "/dfacs/commands", "F_y1", method=method)
    assert np.array_equal(table[:, 0], s.freq_hz)
    assert np.array_equal(table[:, 1], s.asd)
    assert s.status == "complete" and s.rate_hz == 1.0
    # The same estimate from the log's arrays: the samples after the
    # settling, the library's estimator.
    log = dfacs.read_log(log_path, "/dfacs/commands")
    x = log["F_y1"][~log.settling]
    assert s.samples == len(x) and s.settling_skipped_s == log.settling_s
    assert s.start_s == log.time_s[~log.settling][0]
    if method == "welch":
        segment = max(len(x) // 8, 16)
        segment = 1 << (segment - 1).bit_length()  # the next power of two
        spectrum = dfacs.welch(x, 1.0, segment // 2)
    else:
        spectrum = dfacs.lpsd(x, 1.0)
    assert np.array_equal(spectrum.freq_hz[1:], s.freq_hz)
    assert np.array_equal(spectrum.asd[1:], s.asd)
    assert np.array_equal(spectrum.asd, np.sqrt(spectrum.psd))


def test_a_log_reads_into_numpy_with_its_times_metadata_and_settling(log_path):
    log = dfacs.read_log(log_path, "/dfacs/commands")
    assert log.status == "complete"
    assert log.metadata["experiment"] == "force-injection" and log.metadata["scheme"] == "simple"
    assert log.metadata["scenario_hash"] == dfacs.Scenario.nominal().with_overrides(
        {"experiments.force_injection.duration_s": 1000.0}).hash
    assert "F_y1" in log.field_names
    assert set(log.fields) == set(log.field_names) and len(log.field_names) == 18
    t = log.time_s
    assert t.dtype == np.float64 and t[0] == 0.0 and np.all(np.diff(log.time_ns) == 1_000_000_000)
    # Logged from t = 0 through the settling and the 1000 s analysed (less
    # the anti-alias filter's tail).
    settling = log.settling_s
    assert settling > 0 and log.settling.sum() == np.count_nonzero(t < settling)
    assert len(log) == len(t) and 980 <= np.count_nonzero(~log.settling) <= 1000
    for name, values in log.fields.items():
        assert values.dtype == np.float64 and values.shape == t.shape and np.all(np.isfinite(values)), name
    # Parseval: the Welch PSD integrates to the variance of the analysed samples.
    x = log["F_y1"][~log.settling]
    spectrum = dfacs.welch(x, 1.0, 256)
    df = spectrum.freq_hz[1] - spectrum.freq_hz[0]
    assert spectrum.psd[1:].sum() * df == pytest.approx(np.var(x), rel=0.3)
    with pytest.raises(KeyError):
        log["F_y9"]


def test_the_units_in_the_log_are_the_guide_units(log_path):
    with open(os.path.join(ROOT, "GUIDE.md"), encoding="utf-8") as f:
        guide = f.read()
    section = re.search(r"^## MCAP logs\n(.*?)(?=^## )", guide, flags=re.S | re.M).group(1)
    stated = re.findall(r"`(/dfacs/\w+)`: ((?:`unit\.\w+ = [^`]+`(?:, )?)+)", section)
    assert stated, "the GUIDE states no unit"
    checked = 0
    for topic, units in stated:
        log = dfacs.read_log(log_path, topic)
        for field, unit in re.findall(r"`unit\.(\w+) = ([^`]+)`", units):
            assert log.units[field] == unit, (topic, field)
            checked += 1
    assert checked >= 4
    commands = dfacs.read_log(log_path, "/dfacs/commands").units
    assert commands["F_y1"] == "N" and commands["N_z2"] == "N m"
    assert set(commands) == set(dfacs.read_log(log_path, "/dfacs/commands").field_names)


def test_log_and_estimator_errors_name_what_is_wrong(log_path, tmp_path):
    with pytest.raises(dfacs.Error) as caught:
        dfacs.read_log(log_path, "/dfacs/nothing")
    assert "/dfacs/commands" in str(caught.value)
    with pytest.raises(dfacs.Error) as caught:
        dfacs.log_asd(log_path, "/dfacs/commands", "F_y9")
    assert "F_y9" in str(caught.value)
    with pytest.raises(dfacs.SettingError) as caught:
        dfacs.log_asd(log_path, "/dfacs/commands", "F_y1", method="fft")
    assert caught.value.field == "method"
    broken = tmp_path / "cut.mcap"
    broken.write_bytes(log_path.read_bytes()[:5000])
    with pytest.raises(dfacs.Error):
        dfacs.read_log(broken, "/dfacs/commands")
    with pytest.raises(dfacs.SettingError) as caught:
        dfacs.welch([1.0, np.nan, 2.0], 1.0, 2)
    assert caught.value.field == "x"
    with pytest.raises(dfacs.SettingError) as caught:
        dfacs.welch(np.zeros(100), -1.0, 16)
    assert caught.value.field == "fs_hz"
    with pytest.raises(dfacs.SettingError) as caught:
        dfacs.welch(np.zeros(100), 1.0, 1000)
    assert caught.value.field == "segment_len"
