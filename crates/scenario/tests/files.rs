//! Every scenario shipped in `scenarios/` parses and validates, and every kind
//! of bad file gets a message that names the file, the key and what was expected.

use std::path::PathBuf;

use dfacs_scenario::{Scenario, ScenarioError, NOMINAL_TOML};
use proptest::prelude::*;

fn scenarios_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios")
}

fn nominal_with(from: &str, to: &str) -> Result<Scenario, ScenarioError> {
    assert!(
        NOMINAL_TOML.contains(from),
        "test setup: `{from}` not in nominal.toml"
    );
    Scenario::from_toml("bad.toml", &NOMINAL_TOML.replacen(from, to, 1))
}

#[test]
fn every_shipped_scenario_is_valid() {
    let mut count = 0;
    for entry in std::fs::read_dir(scenarios_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let s = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
            assert!(!s.name().is_empty());
            count += 1;
        }
    }
    assert!(
        count >= 2,
        "expected nominal.toml and lpf.toml, found {count} files"
    );
}

#[test]
fn nominal_holds_the_paper_and_lisa_values() {
    let s = Scenario::nominal();
    assert_eq!(s.simulation().dt_s, 0.1);
    assert!((s.geometry().opening_angle_deg() - 60.0).abs() < 1e-12);
    assert_eq!(s.test_mass().mass_kg, 1.928);
    // Cube inertia m s^2 / 6.
    assert!((s.test_mass().inertia_kg_m2[(0, 0)] - 1.928 * 0.046f64.powi(2) / 6.0).abs() < 1e-15);
    assert_eq!(s.noise().thrust_force[2].floor, 3.6e-7);
    assert_eq!(s.noise().grs[2].floor, 3.0e-9);
    assert_eq!(s.noise().grs[2].slope, 0.5);
    assert_eq!(s.noise().ldws.floor, 0.2e-9);
    assert_eq!(s.control().suspension_bandwidth_hz, 1.5e-3);
    // LISA acceleration requirement at 1 mHz: 3e-15 * sqrt(1.16) * sqrt(1 + (1/8)^4).
    let expected = 3e-15 * (1.0f64 + 0.16).sqrt() * (1.0 + 0.125f64.powi(4)).sqrt();
    assert!((s.requirements().tm_acceleration.asd(1e-3) - expected).abs() < 1e-30);
    // Every lever component is exercised.
    assert!(s.geometry().lever_m().iter().all(|v| v.abs() > 1e-3));
    assert!(!s.stiffness().enabled && !s.crosstalk().enabled);
}

#[test]
fn lpf_scenario_has_pathfinder_mass_properties() {
    let s = Scenario::load(&scenarios_dir().join("lpf.toml")).unwrap();
    assert_eq!(s.spacecraft().mass_kg, 422.7);
    assert_eq!(
        s.spacecraft().inertia_kg_m2.diagonal().as_slice(),
        &[202.5, 209.7, 191.7]
    );
    assert!((s.geometry().lever_m().norm() - 0.376).abs() < 1e-3);
}

fn message(r: Result<Scenario, ScenarioError>) -> String {
    r.expect_err("expected the scenario to be rejected")
        .to_string()
}

#[test]
fn out_of_range_value_names_key_value_and_range() {
    let m = message(nominal_with(
        "opening_angle_deg = 60.0",
        "opening_angle_deg = 75.0",
    ));
    assert!(
        m.starts_with("bad.toml: geometry.opening_angle_deg = 75"),
        "{m}"
    );
    assert!(m.contains("(line "), "{m}");
    assert!(m.contains("expected 50..70 deg"), "{m}");
}

#[test]
fn unknown_key_is_rejected_with_its_path() {
    let m = message(nominal_with(
        "[geometry]\n",
        "[geometry]\nopening_angel_deg = 60.0\n",
    ));
    assert!(m.contains("geometry.opening_angel_deg"), "{m}");
    assert!(m.contains("unknown key"), "{m}");
    assert!(m.contains("opening_angle_deg"), "expected keys listed: {m}");
}

#[test]
fn wrong_type_names_key_and_expected_type() {
    let m = message(nominal_with(
        "dfacs_rate_hz = 10.0",
        "dfacs_rate_hz = \"fast\"",
    ));
    assert!(m.contains("simulation.dfacs_rate_hz"), "{m}");
    assert!(m.contains("(line "), "{m}");
    assert!(
        m.contains("expected f64") || m.contains("expected a"),
        "{m}"
    );
}

#[test]
fn wrong_array_element_names_its_index() {
    let m = message(nominal_with(
        "[1.8e-9, 1.8e-9, 3.0e-9]",
        "[1.8e-9, 1.8e-9, -3.0e-9]",
    ));
    assert!(
        m.contains("noise.grs.position_floor_m_per_sqrt_hz[2] = -3e-9"),
        "{m}"
    );
    let m = message(nominal_with("[1.8e-9, 1.8e-9, 3.0e-9]", "[1.8e-9, 1.8e-9]"));
    assert!(m.contains("noise.grs.position_floor_m_per_sqrt_hz"), "{m}");
}

#[test]
fn missing_key_is_named() {
    let m = message(nominal_with("side_m = 0.046", "# side removed"));
    assert!(m.contains("test_masses.side_m"), "{m}");
    assert!(m.contains("missing key"), "{m}");
}

#[test]
fn syntax_error_names_line() {
    let line = NOMINAL_TOML
        .lines()
        .position(|l| l.starts_with("seed = 1"))
        .unwrap()
        + 1;
    let m = message(nominal_with("seed = 1", "seed = = 1"));
    assert!(
        m.starts_with(&format!("bad.toml: line {line}: invalid TOML")),
        "{m}"
    );
}

#[test]
fn unsupported_slope_and_bad_inertia_are_rejected() {
    let m = message(nominal_with("x_slope = 2.0", "x_slope = 1.5"));
    assert!(
        m.contains("noise.ifo.x_slope = 1.5") && m.contains("one of 0"),
        "{m}"
    );
    let m = message(nominal_with("[1020.0, 3.0, -5.0]", "[-1020.0, 3.0, -5.0]"));
    assert!(
        m.contains("spacecraft.inertia_kg_m2") && m.contains("positive-definite"),
        "{m}"
    );
}

#[test]
fn unreadable_file_names_the_path() {
    let m = message(Scenario::load(std::path::Path::new(
        "/nonexistent/dir/x.toml",
    )));
    assert!(m.starts_with("/nonexistent/dir/x.toml: "), "{m}");
}

/// One random mutation of the nominal text.
fn mutate(text: &str, kind: u8, a: usize, b: usize) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let n = lines.len();
    match kind % 5 {
        // Delete a line.
        0 => lines
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != a % n)
            .map(|(_, l)| *l)
            .collect::<Vec<_>>()
            .join("\n"),
        // Swap the values of two `key = value` lines.
        1 => {
            let assigns: Vec<usize> = (0..n)
                .filter(|&i| lines[i].contains(" = ") && !lines[i].trim_start().starts_with('#'))
                .collect();
            let (i, j) = (assigns[a % assigns.len()], assigns[b % assigns.len()]);
            let value = |l: &str| l.split_once(" = ").map(|(_, v)| v.to_string()).unwrap();
            let key = |l: &str| l.split_once(" = ").map(|(k, _)| k.to_string()).unwrap();
            let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
            out[i] = format!("{} = {}", key(lines[i]), value(lines[j]));
            out[j] = format!("{} = {}", key(lines[j]), value(lines[i]));
            out.join("\n")
        }
        // Replace a value with a string, a boolean or an out-of-range number.
        2 => {
            let bad = ["\"text\"", "true", "-1.0e30", "[]", "nan"][b % 5];
            lines
                .iter()
                .enumerate()
                .map(|(i, l)| {
                    if i == a % n {
                        if let Some((k, _)) = l.split_once(" = ") {
                            return format!("{k} = {bad}");
                        }
                    }
                    l.to_string()
                })
                .collect::<Vec<_>>()
                .join("\n")
        }
        // Truncate anywhere (on a char boundary).
        3 => {
            let mut cut = a % (text.len() + 1);
            while !text.is_char_boundary(cut) {
                cut -= 1;
            }
            text[..cut].to_string()
        }
        // Duplicate a line.
        _ => {
            let mut out: Vec<&str> = lines.clone();
            out.insert(a % n, lines[b % n]);
            out.join("\n")
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_scenarios_never_panic_and_errors_are_located(kind in 0u8..5, a in 0usize..20000, b in 0usize..20000) {
        let text = mutate(NOMINAL_TOML, kind, a, b);
        match Scenario::from_toml("mutated.toml", &text) {
            Ok(s) => prop_assert!(s.simulation().dt_s > 0.0),
            Err(e) => {
                prop_assert_eq!(&e.file, "mutated.toml");
                prop_assert!(e.key.is_some() || e.line.is_some(), "error names neither key nor line: {}", e);
                prop_assert!(e.to_string().starts_with("mutated.toml: "));
            }
        }
    }
}

/// Values that used to be accepted silently (or crash later) are refused at
/// load, naming the key and the physical range.
#[test]
fn physical_ranges_refuse_absurd_values_by_key() {
    let cases = [
        (
            "mass_kg = 2000.0",
            "mass_kg = 1.0e12",
            "spacecraft.mass_kg = 1e12",
            "between 10 and 100 000 kg",
        ),
        (
            "mass_kg = 1.928",
            "mass_kg = 1.0e-12",
            "test_masses.mass_kg",
            "between 0.001 and 100 kg",
        ),
        (
            "x_corner_hz = 1.0e-3",
            "x_corner_hz = 6.0",
            "noise.ifo.x_corner_hz = 6",
            "below the Nyquist frequency 5 Hz",
        ),
        (
            "noise_low_freq_limit_hz = 5.0e-7",
            "noise_low_freq_limit_hz = 1.0e-300",
            "simulation.noise_low_freq_limit_hz",
            "between 1e-9 Hz",
        ),
        (
            "x_floor_m_per_sqrt_hz = 1.0e-12",
            "x_floor_m_per_sqrt_hz = 1.0e300",
            "noise.ifo.x_floor_m_per_sqrt_hz",
            "between 0 and 1",
        ),
        (
            "amplitude_n = 1.0e-6",
            "amplitude_n = 1.0e300",
            "experiments.force_injection.amplitude_n",
            "linearised",
        ),
        (
            "jitter_longitudinal_m_per_sqrt_hz = 2.0e-9",
            "jitter_longitudinal_m_per_sqrt_hz = 1.0e300",
            "requirements.jitter_longitudinal_m_per_sqrt_hz",
            "at most 1",
        ),
        (
            "drag_free_bandwidth_hz = 0.2",
            "drag_free_bandwidth_hz = 1.0e300",
            "control.drag_free_bandwidth_hz",
            "Nyquist",
        ),
        (
            "freq_hz = [0.01, 0.02, 0.03]",
            "freq_hz = [0.01, 0.02, 0.03, 0.04]",
            "experiments.force_injection.freq_hz",
            "expected exactly 3 values",
        ),
        (
            "housing1_from_com_m = [0.433, 0.250, 0.012]",
            "housing1_from_com_m = [0.433, 0.250, 0.012, 1.0]",
            "geometry.housing1_from_com_m",
            "expected exactly 3 values",
        ),
        (
            "  [-5.0, 2.0, 1800.0],\n",
            "  [-5.0, 2.0, 1800.0],\n  [0.0, 0.0, 1.0],\n",
            "spacecraft.inertia_kg_m2",
            "expected exactly 3 values",
        ),
        (
            "[1020.0, 3.0, -5.0]",
            "[1020.0, 3.0, -5.0, 0.0]",
            "spacecraft.inertia_kg_m2",
            "expected exactly 3 values",
        ),
    ];
    for (from, to, key, expected) in cases {
        let e = message(nominal_with(from, to));
        assert!(
            e.starts_with("bad.toml: ") && e.contains(key) && e.contains(expected),
            "{to}: {e}"
        );
    }
    // The plant angles are a list of any length.
    let s = nominal_with(
        "plant_angles_deg = [59.0, 59.5, 60.5, 61.0]",
        "plant_angles_deg = [59.0, 59.5, 60.5, 61.0, 62.0]",
    )
    .unwrap();
    assert_eq!(s.experiments().plant_angles_deg.len(), 5);
}

/// A dispersion no realisation could use is refused at load; one that
/// only partly leaves the key's range is accepted (those draws fail).
#[test]
fn dispersions_without_valid_draws_are_refused() {
    let campaign = |dispersion: &str| {
        let text = format!(
            "{NOMINAL_TOML}\n[montecarlo]\nwork = [\"isolation_residual\"]\n\n[[montecarlo.dispersion]]\n{dispersion}\n"
        );
        Scenario::from_toml("mc.toml", &text)
    };
    // A truncation interval 500 sigma from the mean holds no mass.
    let e = message(campaign(
        "path = \"crosstalk.c_xz\"\ndistribution = \"truncated_normal\"\nmean = 1.0e-3\nsigma = 1.0e-4\nlow = 0.05\nhigh = 0.06",
    ));
    assert!(
        e.contains("montecarlo.dispersion[0]") && e.contains("holds a fraction"),
        "{e}"
    );
    // Every quantile outside 50..70 deg.
    let e = message(campaign(
        "path = \"geometry.opening_angle_deg\"\ndistribution = \"uniform\"\nlow = 80.0\nhigh = 90.0",
    ));
    assert!(
        e.contains("montecarlo.dispersion[0]")
            && e.contains(
                "no draw of this uniform distribution is a valid geometry.opening_angle_deg"
            )
            && e.contains("expected 50..70 deg"),
        "{e}"
    );
    // Partly outside: accepted.
    campaign(
        "path = \"geometry.opening_angle_deg\"\ndistribution = \"uniform\"\nlow = 60.0\nhigh = 76.0",
    )
    .unwrap();
}

#[test]
fn a_seed_outside_0_to_2_pow_63_minus_1_is_refused_at_load() {
    let too_big = nominal_with("seed = 1 ", "seed = 9223372036854775808 ").unwrap_err();
    assert_eq!(too_big.kind, dfacs_scenario::ErrorKind::OutOfRange);
    assert_eq!(too_big.key.as_deref(), Some("simulation.seed"));
    let text = too_big.to_string();
    assert!(
        text.starts_with("bad.toml: simulation.seed = 9223372036854775808 (line 16): expected")
            && text.contains("0 to 2^63-1"),
        "{text}"
    );
    let s = nominal_with("seed = 1 ", "seed = 9223372036854775807 ").unwrap();
    assert_eq!(s.simulation().seed, i64::MAX as u64);

    let campaign = std::fs::read_to_string(scenarios_dir().join("montecarlo.toml")).unwrap();
    let text = campaign.replacen("seed = 2026", "seed = 18446744073709551615", 1);
    let e = Scenario::from_toml("mc.toml", &text).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("montecarlo.seed"));
    assert!(e.to_string().contains("0 to 2^63-1"), "{e}");
}

#[test]
fn a_duplicate_key_or_table_is_named() {
    let e = nominal_with("seed = 1 ", "seed = 1\nseed = 2 ").unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains("line 17") && text.contains("duplicate key `seed`"),
        "{text}"
    );
    let e = nominal_with("[spacecraft]", "[spacecraft]\n[spacecraft]").unwrap_err();
    assert!(e.to_string().contains("duplicate key `spacecraft`"), "{e}");
}

#[test]
fn echoed_keys_and_values_are_cut_to_a_readable_length() {
    let key = "k".repeat(1 << 20);
    let e = nominal_with("[spacecraft]", &format!("[spacecraft]\n{key} = 1.0")).unwrap_err();
    assert_eq!(e.kind, dfacs_scenario::ErrorKind::UnknownKey);
    let text = e.to_string();
    assert!(text.len() < 2000, "{} bytes", text.len());
    assert!(
        text.contains(&format!("spacecraft.{}...", "k".repeat(69))),
        "{text}"
    );
    // A megabyte string where a number goes.
    let e = nominal_with("mass_kg = 2000.0", &format!("mass_kg = \"{key}\"")).unwrap_err();
    assert!(e.to_string().len() < 2000);
    // An edit's value and origin too.
    let edit = format!("spacecraft.mass_kg=\"{key}\"").parse().unwrap();
    let e = Scenario::nominal().with_overrides(&[edit]).unwrap_err();
    assert!(e.to_string().len() < 2000);
}

#[test]
fn tiny_and_huge_refused_values_are_shown_in_exponent_form() {
    for (value, shown) in [("1e-300", "1e-300"), ("1e300", "1e300")] {
        let e = nominal_with("mass_kg = 2000.0", &format!("mass_kg = {value}")).unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains(&format!("spacecraft.mass_kg = {shown} ")),
            "{text}"
        );
        assert!(!text.contains("0.0000"), "{text}");
    }
    let e = nominal_with(
        "noise_low_freq_limit_hz = 5.0e-7",
        "noise_low_freq_limit_hz = 1e-12",
    )
    .unwrap_err();
    assert!(e.to_string().contains("= 1e-12 "), "{e}");
}
