//! The unit tests of dfacs-scenario's modules, one module each, on its public
//! API. They live here rather than in the library so that `cargo test` does
//! not compile the whole crate a second time with `cfg(test)` (the crate's
//! `[lib] test = false`).

mod montecarlo {
    use dfacs_scenario::montecarlo::*;
    #[allow(unused_imports)]
    use dfacs_scenario::*;

    /// Every numeric leaf of `value` with its dotted path.
    fn leaves(prefix: &str, value: &toml::Value, out: &mut Vec<(String, f64)>) {
        match value {
            toml::Value::Table(t) => {
                for (k, v) in t {
                    let p = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    leaves(&p, v, out);
                }
            }
            toml::Value::Array(a) => {
                for (i, v) in a.iter().enumerate() {
                    leaves(&format!("{prefix}[{i}]"), v, out);
                }
            }
            toml::Value::Float(f) => out.push((prefix.to_string(), *f)),
            toml::Value::Integer(i) => out.push((prefix.to_string(), *i as f64)),
            _ => {}
        }
    }

    #[test]
    fn every_numeric_key_of_the_nominal_file_reads_back() {
        let table: toml::Value = dfacs_scenario::NOMINAL_TOML
            .parse::<toml::Table>()
            .unwrap()
            .into();
        let mut all = Vec::new();
        leaves("", &table, &mut all);
        assert!(all.len() > 60);
        let s = Scenario::nominal();
        for (path, v) in all {
            let back = read_back(&s, &path).unwrap_or_else(|| panic!("{path}"));
            assert!(
                (back - v).abs() <= 1e-12 * v.abs(),
                "{path}: file {v}, read back {back}"
            );
        }
    }

    fn campaign(dispersions: &str) -> Result<Scenario, ScenarioError> {
        let text = format!(
            "{}\n[montecarlo]\nseed = 1\nwork = [\"budget_rms\"]\n{dispersions}",
            dfacs_scenario::NOMINAL_TOML
        );
        Scenario::from_toml("mc.toml", &text)
    }

    #[test]
    fn applied_values_reach_the_validated_scenario() {
        let s = campaign(
            "[[montecarlo.dispersion]]\npath = \"geometry.housing2_from_com_m[1]\"\n\
             distribution = \"uniform\"\nlow = -0.3\nhigh = -0.2\n\
             [[montecarlo.dispersion]]\npath = \"control.computation_delay_samples\"\n\
             distribution = \"fixed\"\nvalue = 0.8\n",
        )
        .unwrap();
        let c = s.montecarlo.as_ref().unwrap();
        assert!(c.dispersions[1].integer);
        let applied = c.apply(&[-0.27, 0.8]).unwrap();
        assert!(applied.montecarlo.is_none());
        assert_eq!(
            read_back(&applied, "geometry.housing2_from_com_m[1]"),
            Some(-0.27)
        );
        assert_eq!(applied.control.computation_delay_samples, 1);
        // A draw outside the key's range is that key's validation error.
        let err = c.apply(&[-20.0, 0.0]).unwrap_err();
        assert_eq!(err.file, "mc.toml");
        assert!(err
            .key
            .unwrap()
            .starts_with("geometry.housing2_from_com_m[1]"));
    }

    #[test]
    fn keys_a_campaign_never_applies_are_refused() {
        for (path, says) in [
            ("experiments.estimator.duration_s", "montecarlo.duration_s"),
            ("experiments.guidance.duration_s", "montecarlo.duration_s"),
            ("simulation.dfacs_rate_hz", "base scenario's rate"),
            ("simulation.seed", "montecarlo.seed"),
            (
                "experiments.opening_angle.plant_angles_deg[1]",
                "geometry.opening_angle_deg",
            ),
        ] {
            let err = campaign(&format!(
                "[[montecarlo.dispersion]]\npath = \"{path}\"\n\
                 distribution = \"fixed\"\nvalue = 1.0\n"
            ))
            .unwrap_err();
            let text = err.to_string();
            assert!(
                text.contains("mc.toml") && text.contains(path) && text.contains(says),
                "{path}: {text}"
            );
        }
        // What a campaign does apply stays dispersable.
        // (The low-frequency limit must stay below every noise corner, the
        // lowest at 0.5 mHz.)
        for (path, value) in [
            ("experiments.estimator.freq_hz", 1.0e-3),
            ("experiments.force_injection.freq_hz[2]", 1.0e-3),
            ("simulation.noise_low_freq_limit_hz", 1.0e-4),
        ] {
            campaign(&format!(
                "[[montecarlo.dispersion]]\npath = \"{path}\"\n\
                 distribution = \"fixed\"\nvalue = {value:e}\n"
            ))
            .unwrap_or_else(|e| panic!("{path}: {e}"));
        }
    }

    #[test]
    fn distributions_sample_inside_their_support() {
        let mut u = 0.0;
        let mut uniform = || {
            u = (u + 0.37) % 1.0;
            u
        };
        let mut normal = || 3.0;
        let t = Distribution::TruncatedNormal {
            mean: 0.0,
            sigma: 1.0,
            low: -1.0,
            high: 1.0,
        };
        assert_eq!(t.sample(&mut uniform, &mut normal), None);
        let l = Distribution::LogUniform {
            low: 1e-3,
            high: 1e-1,
        };
        for _ in 0..10 {
            let v = l.sample(&mut uniform, &mut normal).unwrap();
            assert!((1e-3..1e-1).contains(&v));
        }
    }
}

mod overrides {
    use dfacs_scenario::*;

    #[test]
    fn no_override_is_the_scenario_unchanged() {
        let s = Scenario::nominal();
        assert_eq!(s.with_overrides(&[]).unwrap(), s);
    }

    #[test]
    fn an_override_changes_the_value_the_text_and_the_hash() {
        let s = Scenario::nominal();
        let o = Override::float("geometry.opening_angle_deg", 62.0, "--opening-angle-deg");
        let e = s.with_overrides(&[o]).unwrap();
        assert!((e.geometry.opening_angle_rad() - 62f64.to_radians()).abs() < 1e-15);
        // Housings stay put, as `Geometry::with_opening_angle_deg` keeps them.
        for tm in dfacs_geometry::TestMass::BOTH {
            assert_eq!(
                e.geometry.housing_from_com_m(tm),
                s.geometry.housing_from_com_m(tm)
            );
        }
        assert_eq!(e.geometry, s.geometry.with_opening_angle_deg(62.0).unwrap());
        assert_ne!(e.hash(), s.hash());
        assert_eq!(e.overrides, vec!["geometry.opening_angle_deg = 62.0"]);
        // The edited text is a scenario file that reads back to the same run.
        let again = Scenario::from_toml("again.toml", &e.text).unwrap();
        assert_eq!(again.geometry, e.geometry);
        assert_eq!(again.experiments, e.experiments);
        // Everything else is untouched.
        assert_eq!(e.noise, s.noise);
        assert_eq!(e.control, s.control);
        assert_eq!(e.experiments, s.experiments);
    }

    #[test]
    fn arrays_and_integers_are_edited_whole() {
        let s = Scenario::nominal();
        let e = s
            .with_overrides(&[
                Override::floats(
                    "experiments.force_injection.freq_hz",
                    &[0.011, 0.021, 0.031],
                    "--freq-hz",
                ),
                Override::integer("simulation.seed", 42, "--seed").unwrap(),
            ])
            .unwrap();
        assert_eq!(e.experiments.force_injection.freq_hz, [0.011, 0.021, 0.031]);
        assert_eq!(e.simulation.seed, 42);
        assert_eq!(e.overrides.len(), 2);
    }

    #[test]
    fn a_refused_value_names_the_flag_and_the_key() {
        let s = Scenario::nominal();
        let o = Override::float("geometry.opening_angle_deg", 75.0, "--opening-angle-deg");
        let e = s.with_overrides(&[o]).unwrap_err().to_string();
        assert!(
            e.contains("--opening-angle-deg 75")
                && e.contains("geometry.opening_angle_deg")
                && e.contains("50..70"),
            "{e}"
        );
        let o = Override::floats(
            "experiments.guidance.freq_hz",
            &[0.1, 7.0, 0.3],
            "--freq-hz",
        );
        let e = s.with_overrides(&[o]).unwrap_err().to_string();
        assert!(e.contains("--freq-hz") && e.contains("freq_hz[1]"), "{e}");
    }
}
