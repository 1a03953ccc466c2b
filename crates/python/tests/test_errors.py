"""Bad input raises a dfacs exception naming what is wrong; nothing
panics into Python."""

import numpy as np
import pytest

import dfacs


def test_a_misspelt_key_is_a_scenario_error_naming_it():
    with pytest.raises(dfacs.ScenarioError) as caught:
        dfacs.Scenario.nominal().with_overrides({"spacecraft.mas_kg": 600.0})
    e = caught.value
    assert e.key == "spacecraft.mas_kg"
    assert e.kind == "unknown_key"
    assert "spacecraft.mas_kg" in str(e)
    assert isinstance(e, dfacs.Error) and isinstance(e, ValueError)
    with pytest.raises(dfacs.ScenarioError) as caught:
        dfacs.Scenario.nominal().get("spacecraft.mas_kg")
    assert caught.value.key == "spacecraft.mas_kg" and caught.value.kind == "unknown_key"


def test_an_out_of_range_value_names_the_range_and_who_set_it():
    with pytest.raises(dfacs.ScenarioError) as caught:
        dfacs.Scenario.nominal().with_overrides({"geometry.opening_angle_deg": 160.0})
    e = caught.value
    assert e.kind == "out_of_range"
    assert e.key == "geometry.opening_angle_deg"
    assert e.expected.startswith("expected") and "50..70 deg" in e.expected
    assert e.value == "160"
    assert "with_overrides geometry.opening_angle_deg = 160.0" in e.origin
    assert "50..70 deg" in str(e)


def test_a_file_error_names_the_file_and_line():
    text = dfacs.Scenario.nominal().to_toml().replace("opening_angle_deg = 60.0", "opening_angle_deg = 160.0")
    with pytest.raises(dfacs.ScenarioError) as caught:
        dfacs.Scenario.from_toml(text, "mine.toml")
    e = caught.value
    assert e.file == "mine.toml" and e.line is not None and e.line > 1
    assert text.splitlines()[e.line - 1].startswith("opening_angle_deg")
    with pytest.raises(dfacs.ScenarioError) as caught:
        dfacs.Scenario.load("/nonexistent/dfacs/none.toml")
    assert caught.value.kind == "io" and caught.value.file == "/nonexistent/dfacs/none.toml"


def test_a_value_without_a_toml_form_or_of_the_wrong_type_is_refused():
    with pytest.raises(dfacs.ScenarioError) as caught:
        dfacs.Scenario.nominal().with_overrides({"spacecraft.mass_kg": None})
    assert caught.value.kind == "wrong_type" and caught.value.key == "spacecraft.mass_kg"
    with pytest.raises(dfacs.ScenarioError) as caught:
        dfacs.Scenario.nominal().with_overrides({"spacecraft.mass_kg": "heavy"})
    assert caught.value.kind == "wrong_type"


def test_any_toml_value_edits_and_reads_back():
    inertia = [[2000.0, 0.0, 0.0], [0.0, 1800.0, 0.0], [0.0, 0.0, 2500.0]]
    s = dfacs.Scenario.nominal().with_overrides(
        {
            "spacecraft.mass_kg": np.float64(610.5),
            "spacecraft.inertia_kg_m2": np.array(inertia),
            "crosstalk.enabled": True,
            "name": "mine",
            "control.computation_delay_samples": np.int64(0),
        }
    )
    assert s.get("spacecraft.mass_kg") == 610.5
    assert s.get("spacecraft.inertia_kg_m2") == inertia
    assert s.get("spacecraft.inertia_kg_m2[1][1]") == 1800.0
    assert s.get("crosstalk.enabled") is True
    assert s.name == s.get("name") == "mine"
    assert s.get("control.computation_delay_samples") == 0
    assert len(s.overrides) == 5
    assert ("spacecraft.mass_kg", "kg", "float") in dfacs.keys()


def test_call_arguments_are_checked_by_name():
    cl = dfacs.ClosedLoop(dfacs.Scenario.nominal())
    with pytest.raises(dfacs.SettingError) as caught:
        cl.frequency_response("inj_F_Y", "F_y1", [0.01, np.nan])
    assert caught.value.field == "freq_hz" and "element 1" in str(caught.value)
    with pytest.raises(dfacs.SettingError) as caught:
        cl.frequency_response("inj_F_Y", "F_y1", np.ones((2, 2)))
    assert caught.value.field == "freq_hz" and "1-D" in str(caught.value)
    with pytest.raises(dfacs.SettingError) as caught:
        cl.frequency_response("inj_F_Y", "F_y1", [1e3])
    assert "Nyquist" in str(caught.value)
    with pytest.raises(dfacs.SettingError) as caught:
        cl.frequency_response("inj_F_Y", "F_y9", 0.01)
    assert caught.value.field == "outputs" and caught.value.value == "F_y9"
    with pytest.raises(dfacs.SettingError) as caught:
        dfacs.ClosedLoop(dfacs.Scenario.nominal(), "optimum")
    assert caught.value.field == "scheme" and "optimal-no-lever" in str(caught.value)
    with pytest.raises(dfacs.SettingError) as caught:
        dfacs.budget(dfacs.Scenario.nominal(), "F_y1", points=1)
    assert caught.value.field == "points"
    with pytest.raises(dfacs.Error):
        dfacs.budget(dfacs.Scenario.nominal(), "no_such_output", points=10)


def test_a_campaign_needs_a_campaign_section_and_realisations():
    with pytest.raises(dfacs.Error) as caught:
        dfacs.montecarlo(dfacs.Scenario.nominal(), 4)
    assert "no [montecarlo] section" in str(caught.value)
    campaign = dfacs.Scenario.nominal().with_overrides(
        {"montecarlo": {"seed": 7, "work": ["isolation_residual"], "dispersion": [
            {"path": "geometry.opening_angle_deg", "distribution": "uniform", "low": 59.0, "high": 61.0}]}}
    )
    with pytest.raises(dfacs.SettingError) as caught:
        dfacs.montecarlo(campaign, 0)
    assert caught.value.field == "realizations"
    with pytest.raises(dfacs.SettingError) as caught:
        dfacs.montecarlo(campaign, 2).metric("no_such_metric")
    assert "isolation_residual" in str(caught.value)
