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
        let c = s.montecarlo().unwrap();
        assert!(c.dispersions[1].integer);
        let applied = c.apply(&[-0.27, 0.8]).unwrap();
        assert!(applied.montecarlo().is_none());
        assert_eq!(
            read_back(&applied, "geometry.housing2_from_com_m[1]"),
            Some(-0.27)
        );
        assert_eq!(applied.control().computation_delay_samples, 1);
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
    #[allow(unused_imports)]
    use dfacs_scenario::keys;
    use dfacs_scenario::*;

    #[test]
    fn no_override_is_the_scenario_unchanged() {
        let s = Scenario::nominal();
        assert_eq!(s.with_overrides(&[]).unwrap(), s);
    }

    #[test]
    fn an_override_changes_the_value_the_text_and_the_hash() {
        let s = Scenario::nominal();
        let o = Override::new("geometry.opening_angle_deg", 62.0).by("--opening-angle-deg");
        let e = s.with_overrides(&[o]).unwrap();
        assert!((e.geometry().opening_angle_rad() - 62f64.to_radians()).abs() < 1e-15);
        // Housings stay put, as `Geometry::with_opening_angle_deg` keeps them.
        for tm in dfacs_geometry::TestMass::BOTH {
            assert_eq!(
                e.geometry().housing_from_com_m(tm),
                s.geometry().housing_from_com_m(tm)
            );
        }
        assert_eq!(
            *e.geometry(),
            s.geometry().with_opening_angle_deg(62.0).unwrap()
        );
        assert_ne!(e.hash(), s.hash());
        let recorded: Vec<String> = e.overrides().iter().map(ToString::to_string).collect();
        assert_eq!(recorded, ["geometry.opening_angle_deg = 62.0"]);
        assert_eq!(e.source(), s.source());
        // The edited text is a scenario file that reads back to the same run.
        let again = Scenario::from_toml("again.toml", e.text()).unwrap();
        assert_eq!(again.geometry(), e.geometry());
        assert_eq!(again.experiments(), e.experiments());
        // Everything else is untouched.
        assert_eq!(e.noise(), s.noise());
        assert_eq!(e.control(), s.control());
        assert_eq!(e.experiments(), s.experiments());
    }

    #[test]
    fn arrays_and_integers_are_edited_whole() {
        let s = Scenario::nominal();
        let e = s
            .with_overrides(&[
                Override::new(
                    "experiments.force_injection.freq_hz",
                    vec![0.011, 0.021, 0.031],
                )
                .by("--freq-hz"),
                Override::integer("simulation.seed", 42)
                    .unwrap()
                    .by("--seed"),
            ])
            .unwrap();
        assert_eq!(
            e.experiments().force_injection.freq_hz,
            [0.011, 0.021, 0.031]
        );
        assert_eq!(e.simulation().seed, 42);
        assert_eq!(e.overrides().len(), 2);
        assert!(Override::integer("simulation.seed", u64::MAX).is_err());
    }

    #[test]
    fn bools_strings_matrices_elements_and_tables_can_be_set() {
        let s = Scenario::nominal();
        let inertia = [[2100.0, 1.0, 0.0], [1.0, 1900.0, 0.0], [0.0, 0.0, 2600.0]];
        let e = s
            .with_overrides(&[
                Override::new("crosstalk.enabled", true),
                Override::new(
                    "crosstalk.angular_convention",
                    "acceleration_per_angular_acceleration",
                ),
                Override::serialized("spacecraft.inertia_kg_m2", &inertia).unwrap(),
                Override::new("spacecraft.inertia_kg_m2[2][2]", 2700.0),
                Override::new("noise.grs.position_floor_m_per_sqrt_hz[1]", 2.0e-9),
                // A table that is not in the file: created.
                Override::serialized("control.suspension", &toml::toml! { lead_ratio = 10.0 })
                    .unwrap(),
            ])
            .unwrap();
        assert!(e.crosstalk().enabled);
        assert_eq!(
            e.crosstalk().angular_convention,
            AngularCrosstalk::AccelerationPerAngularAcceleration
        );
        let m = e.spacecraft().inertia_kg_m2;
        assert_eq!((m[(0, 0)], m[(0, 1)], m[(2, 2)]), (2100.0, 1.0, 2700.0));
        assert_eq!(e.noise().grs[1].floor, 2.0e-9);
        assert_eq!(e.noise().grs[0], s.noise().grs[0]);
        assert_eq!(e.control().suspension_design.lead_ratio, 10.0);
        assert_eq!(e.control().attitude_design, s.control().attitude_design);
    }

    #[test]
    fn a_refused_value_names_the_origin_and_the_key() {
        let s = Scenario::nominal();
        let o = Override::new("geometry.opening_angle_deg", 75.0).by("--opening-angle-deg");
        let e = s.with_overrides(&[o]).unwrap_err();
        assert_eq!(e.kind, ErrorKind::OutOfRange);
        assert_eq!(e.key.as_deref(), Some("geometry.opening_angle_deg"));
        assert_eq!(e.value.as_deref(), Some("75"));
        assert_eq!(e.origin.as_deref(), Some("--opening-angle-deg"));
        assert_eq!(e.line, None);
        let text = e.to_string();
        assert!(
            text.contains("geometry.opening_angle_deg = 75")
                && text.contains("set by --opening-angle-deg")
                && text.contains("50..70"),
            "{text}"
        );
        let o = Override::new("experiments.guidance.freq_hz", vec![0.1, 7.0, 0.3]).by("--freq-hz");
        let e = s.with_overrides(&[o]).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("experiments.guidance.freq_hz[1]"));
        assert_eq!(e.origin.as_deref(), Some("--freq-hz"));
    }

    #[test]
    fn the_hash_is_of_what_runs_not_of_the_text() {
        let s = Scenario::nominal();
        let same = |t: &Scenario| assert_eq!(t.hash(), s.hash(), "{:?}", t.overrides());
        // No-op edits, as a float and as an integer.
        same(
            &s.with_overrides(&[Override::new("geometry.opening_angle_deg", 60.0)])
                .unwrap(),
        );
        same(
            &s.with_overrides(&[Override::new("geometry.opening_angle_deg", 60)])
                .unwrap(),
        );
        // A default made explicit, a number spelt as an integer, comments,
        // a stiffness diagonal given as its full matrix.
        let d = s.stiffness().per_s2[0];
        let rows: Vec<Vec<f64>> = (0..6)
            .map(|i| (0..6).map(|j| d[(i, j)]).collect())
            .collect();
        let text = NOMINAL_TOML
            .replace("mass_kg = 2000.0", "mass_kg = 2000 # an integer")
            .replace("[control]\n", "[control]\n# a comment\n")
            + "\n[control.attitude]\nlead_ratio = 12.0\n";
        assert_ne!(text, NOMINAL_TOML);
        same(&Scenario::from_toml("other.toml", &text).unwrap());
        // tm1's diagonal written as its full matrix.
        let line =
            "diagonal_per_s2 = [-1.935e-6, -2.8115e-6, -4.6759e-6, -2.0e-6, -2.0e-6, -2.0e-6]";
        assert!(NOMINAL_TOML.contains(line));
        let matrix = format!("matrix_per_s2 = {}", toml::Value::try_from(&rows).unwrap());
        same(
            &Scenario::from_toml("matrix.toml", &NOMINAL_TOML.replacen(line, &matrix, 1)).unwrap(),
        );
        // A value that changes, changes it; back again, the hash is back.
        let moved = s
            .with_overrides(&[Override::new("spacecraft.mass_kg", 2000.5)])
            .unwrap();
        assert_ne!(moved.hash(), s.hash());
        same(
            &moved
                .with_overrides(&[Override::new("spacecraft.mass_kg", 2000.0)])
                .unwrap(),
        );
        // The campaign is part of the identity.
        let campaign = format!("{NOMINAL_TOML}\n[montecarlo]\nwork = [\"budget_rms\"]\n");
        let with = Scenario::from_toml("mc.toml", &campaign).unwrap();
        assert_ne!(with.hash(), s.hash());
        let seeded = with
            .with_overrides(&[Override::new("montecarlo.seed", 7)])
            .unwrap();
        assert_ne!(seeded.hash(), with.hash());
        assert!(s.canonical_toml().contains("mass_kg = 2000.0"));
    }

    /// A value of `key` other than `v` that the key allows, if one is easy
    /// to make (a slightly larger number, the other bool).
    fn other(v: &toml::Value) -> Option<toml::Value> {
        Some(match v {
            toml::Value::Float(f) if *f == 0.0 => toml::Value::Float(1e-9),
            toml::Value::Float(f) => toml::Value::Float(f * 1.0001),
            toml::Value::Integer(i) => toml::Value::Integer(1 - i.min(&1)),
            toml::Value::Boolean(b) => toml::Value::Boolean(!b),
            toml::Value::Array(a) => {
                let mut a = a.clone();
                a[0] = other(&a[0])?;
                toml::Value::Array(a)
            }
            _ => return None,
        })
    }

    #[test]
    fn every_value_is_part_of_the_identity() {
        // Each key of the registry and each campaign setting in turn set to
        // another allowed value: a scenario that runs differently never
        // hashes like the one it came from.
        let campaign = format!(
            "{NOMINAL_TOML}\n[montecarlo]\nwork = [\"budget_rms\"]\noutputs = [\"F_y1\"]\n\
             [[montecarlo.dispersion]]\npath = \"geometry.opening_angle_deg\"\n\
             distribution = \"uniform\"\nlow = 59.0\nhigh = 61.0\n"
        );
        let s = Scenario::from_toml("mc.toml", &campaign).unwrap();
        let mut changed = 0;
        for key in keys::KEYS.iter().filter(|k| k.canonical) {
            let Some(v) = key.read(&s) else { continue };
            let Some(v2) = other(&v) else { continue };
            let Ok(e) = s.with_overrides(&[Override::new(key.path, v2)]) else {
                continue; // a value that key does not allow here
            };
            if key.read(&e) != Some(v.clone()) {
                assert_ne!(e.hash(), s.hash(), "{} changed, the hash did not", key.path);
                changed += 1;
            }
        }
        // (Slopes, 0/1 integers and a few dependent values refuse the nudge.)
        assert!(changed >= 60, "{changed} keys changed");
        for (path, value) in [
            ("montecarlo.seed", toml::Value::Integer(3)),
            ("montecarlo.batch", toml::Value::Integer(4)),
            ("montecarlo.settle_s", toml::Value::Float(100.0)),
            ("montecarlo.frequency_points", toml::Value::Integer(50)),
            ("montecarlo.degraded", toml::Value::Boolean(true)),
            ("montecarlo.band_hz", toml::Value::from(vec![0.002, 0.1])),
            ("montecarlo.dispersion[0].high", toml::Value::Float(60.5)),
        ] {
            let mut doc: toml::Table = campaign.parse().unwrap();
            // An indexed table is no key path for an edit: edit the text.
            let e = if let Some(leaf) = path.strip_prefix("montecarlo.dispersion[0].") {
                let mc = doc.get_mut("montecarlo").unwrap().as_table_mut().unwrap();
                let d = mc.get_mut("dispersion").unwrap().as_array_mut().unwrap();
                d[0].as_table_mut().unwrap().insert(leaf.into(), value);
                Scenario::from_toml("mc.toml", &toml::to_string(&doc).unwrap()).unwrap()
            } else {
                s.with_overrides(&[Override::new(path, value)]).unwrap()
            };
            assert_ne!(e.hash(), s.hash(), "{path} changed, the hash did not");
        }
        // The one spelling that mattered: an integer-valued float key's
        // draws are not rounded, however the file writes its value.
        let spelt = campaign.replace("mass_kg = 2000.0", "mass_kg = 2000");
        let t = Scenario::from_toml("mc.toml", &spelt).unwrap();
        assert_eq!(t.hash(), s.hash());
        let with_mass = |text: &str| {
            Scenario::from_toml(
                "mc.toml",
                &format!(
                    "{text}[[montecarlo.dispersion]]\npath = \"spacecraft.mass_kg\"\n\
                     distribution = \"uniform\"\nlow = 1999.0\nhigh = 2001.0\n"
                ),
            )
            .unwrap()
        };
        for text in [&campaign, &spelt] {
            let c = with_mass(text);
            assert!(
                !c.montecarlo().unwrap().dispersions[1].integer,
                "mass_kg is a float"
            );
        }
        assert_eq!(with_mass(&campaign).hash(), with_mass(&spelt).hash());
    }

    #[test]
    fn an_edited_text_keeps_the_files_comments_and_is_named_effective() {
        let s = Scenario::nominal();
        let comments = |t: &str| t.lines().filter(|l| l.contains('#')).count();
        let e = s
            .with_overrides(&[
                Override::new("spacecraft.mass_kg", 600.0),
                Override::new("noise.grs.position_floor_m_per_sqrt_hz[1]", 2.0e-9),
                Override::new("control.drag_free.z_bandwidth_hz", 0.1),
            ])
            .unwrap();
        assert_eq!(comments(e.text()), comments(s.text()));
        let mass = |t: &str| {
            t.lines()
                .find(|l| l.starts_with("mass_kg"))
                .unwrap()
                .to_string()
        };
        let (before, after) = (mass(s.text()), mass(e.text()));
        assert!(after.starts_with("mass_kg = 600.0"), "{after}");
        let comment = |l: &str| l.split_once('#').map(|(_, c)| c.to_string());
        assert_eq!(
            comment(&after),
            comment(&before),
            "the trailing comment stays"
        );
        assert_eq!(s.attachment_name(), "nominal.toml");
        assert_eq!(e.attachment_name(), "nominal.effective.toml");
        assert_eq!(e.control().drag_free_z_hz(), 0.1);
    }

    #[test]
    fn an_assignment_parses_to_an_edit() {
        let s = Scenario::nominal();
        let edits: Vec<Override> = [
            "spacecraft.mass_kg=600",
            "crosstalk.enabled=true",
            "crosstalk.angular_convention=acceleration_per_angular_acceleration",
            "experiments.force_injection.freq_hz = [0.011, 0.021, 0.031]",
        ]
        .iter()
        .map(|a| a.parse().unwrap())
        .collect();
        let e = s.with_overrides(&edits).unwrap();
        assert_eq!(e.spacecraft().mass_kg, 600.0);
        assert!(e.crosstalk().enabled);
        assert_eq!(e.experiments().force_injection.freq_hz[2], 0.031);
        let bad: Override = "spacecraft.mass_kg=heavy".parse().unwrap();
        let err = s.with_overrides(&[bad]).unwrap_err();
        assert_eq!(err.kind, ErrorKind::WrongType);
        assert_eq!(err.origin.as_deref(), Some("spacecraft.mass_kg=heavy"));
    }

    #[test]
    fn a_value_of_the_wrong_type_is_refused_before_the_validation() {
        let s = Scenario::nominal();
        for (path, value, expected) in [
            (
                "spacecraft.mass_kg",
                toml::Value::from("heavy"),
                "a float in kg",
            ),
            ("crosstalk.enabled", toml::Value::from(1.0), "a bool"),
            ("simulation.seed", toml::Value::from(1.5), "an integer"),
            (
                "noise.grs.position_floor_m_per_sqrt_hz",
                toml::Value::from(vec![1e-9, 1e-9]),
                "a float[3] in m/sqrt(Hz)",
            ),
            (
                "spacecraft.inertia_kg_m2[0]",
                toml::Value::from(vec![1.0]),
                "a row of 3 floats",
            ),
        ] {
            let e = s
                .with_overrides(&[Override::new(path, value).by("a test")])
                .unwrap_err();
            assert_eq!(e.kind, ErrorKind::WrongType, "{path}: {e}");
            assert_eq!(e.key.as_deref(), Some(path));
            assert!(e.message.contains(expected), "{path}: {e}");
        }
        // A float key takes an integer.
        let e = s
            .with_overrides(&[Override::new("spacecraft.mass_kg", 600)])
            .unwrap();
        assert_eq!(e.spacecraft().mass_kg, 600.0);
    }

    #[test]
    fn an_integer_key_takes_an_integral_float_and_a_table_refusal_names_the_edit() {
        let s = Scenario::nominal();
        let e = s
            .with_overrides(&[
                Override::new("control.attitude.roll_off_hz", 1.0),
                Override::new("control.attitude.roll_off_order", 1.0),
            ])
            .unwrap();
        assert_eq!(e.control().attitude_design.roll_off.unwrap().order, 1);
        assert!(
            e.text().contains("roll_off_order = 1\n"),
            "written as an integer"
        );
        let half = s.with_overrides(&[Override::new("simulation.seed", 1.5)]);
        assert_eq!(half.unwrap_err().kind, ErrorKind::WrongType);
        // The refusal names the table (both stiffness spellings given):
        // still the edit's, named by its origin.
        let rows = vec![vec![0.0; 6]; 6];
        let e = s
            .with_overrides(&[Override::serialized("stiffness.tm1.matrix_per_s2", &rows)
                .unwrap()
                .by("a study")])
            .unwrap_err();
        assert_eq!(e.key.as_deref(), Some("stiffness.tm1"));
        assert_eq!(e.origin.as_deref(), Some("a study"));
    }

    #[test]
    fn a_misspelt_key_is_an_unknown_key() {
        let s = Scenario::nominal();
        let e = s
            .with_overrides(&[Override::new("spacecraft.mas_kg", 600.0)])
            .unwrap_err();
        assert_eq!(e.kind, ErrorKind::UnknownKey);
        assert_eq!(e.key.as_deref(), Some("spacecraft.mas_kg"));
        assert!(e.message.contains("mass_kg"), "the keys it has: {e}");
        let e = s
            .with_overrides(&[Override::new("spacecraft..mass_kg", 600.0)])
            .unwrap_err();
        assert_eq!(e.kind, ErrorKind::InvalidPath);
    }
}

mod keys {
    use dfacs_scenario::keys::{key, KeyType, KEYS};
    use dfacs_scenario::*;

    /// The unit a key's name spells (`_n_m_per_sqrt_hz`: `N m/sqrt(Hz)`),
    /// `1` without a unit suffix: the naming convention of scenario keys.
    fn unit_of_suffix(path: &str) -> &'static str {
        const SUFFIXES: [(&str, &str); 17] = [
            ("_n_m_per_sqrt_hz", "N m/sqrt(Hz)"),
            ("_n_per_sqrt_hz", "N/sqrt(Hz)"),
            ("_m_per_s2_per_sqrt_hz", "m s^-2/sqrt(Hz)"),
            ("_rad_per_sqrt_hz", "rad/sqrt(Hz)"),
            ("_m_per_sqrt_hz", "m/sqrt(Hz)"),
            ("_m_per_rad", "m/rad"),
            ("_per_s2", "s^-2"),
            ("_kg_m2", "kg m^2"),
            ("_samples", "samples"),
            ("_hz", "Hz"),
            ("_kg", "kg"),
            ("_deg", "deg"),
            ("_rad", "rad"),
            ("_n_m", "N m"),
            ("_n", "N"),
            ("_m", "m"),
            ("_s", "s"),
        ];
        let leaf = path.rsplit('.').next().unwrap_or_default();
        SUFFIXES
            .iter()
            .find(|(suffix, _)| leaf.ends_with(suffix))
            .map_or("1", |(_, unit)| unit)
    }

    #[test]
    fn every_key_is_named_for_its_unit_and_declared_once() {
        for (i, k) in KEYS.iter().enumerate() {
            assert_eq!(k.unit, unit_of_suffix(k.path), "{}", k.path);
            assert!(
                KEYS[..i].iter().all(|o| o.path != k.path),
                "{} declared twice",
                k.path
            );
            assert_eq!(key(&format!("{}[0]", k.path)).unwrap().path, k.path);
        }
    }

    /// Every value of `v` as `(path, leaf value)`.
    fn leaves(prefix: &str, v: &toml::Value, out: &mut Vec<(String, toml::Value)>) {
        match v {
            toml::Value::Table(t) => {
                for (k, v) in t {
                    let p = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    if key(&p).is_some() {
                        out.push((p, v.clone()));
                    } else {
                        leaves(&p, v, out);
                    }
                }
            }
            other => out.push((prefix.to_string(), other.clone())),
        }
    }

    #[test]
    fn every_key_of_the_shipped_files_is_registered_with_its_type_and_reads_back() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
        for name in ["nominal.toml", "lpf.toml", "montecarlo.toml"] {
            let text = std::fs::read_to_string(dir.join(name)).unwrap();
            let mut table: toml::Table = text.parse().unwrap();
            table.remove("montecarlo");
            let s = Scenario::from_toml(name, &text).unwrap();
            let mut all = Vec::new();
            leaves("", &toml::Value::Table(table), &mut all);
            assert!(all.len() > 60, "{name}");
            for (path, v) in all {
                let k = key(&path).unwrap_or_else(|| panic!("{name}: `{path}` is not registered"));
                let ty = k.ty.name();
                let ok = match k.ty {
                    KeyType::Float => v.is_float() || v.is_integer(),
                    KeyType::Integer => v.is_integer(),
                    KeyType::Bool => v.is_bool(),
                    KeyType::String => v.is_str(),
                    _ => v.is_array(),
                };
                assert!(ok, "{name}: `{path}` is {v}, registered as {ty}");
                // The read-back is the file's value (a number to rounding:
                // the TM side is stored as given).
                let back = k.read(&s).unwrap_or_else(|| panic!("{path} reads back"));
                let as_f64 = |v: &toml::Value| v.as_float().or(v.as_integer().map(|i| i as f64));
                match (as_f64(&v), as_f64(&back)) {
                    (Some(a), Some(b)) => assert_eq!(a, b, "{path}"),
                    _ if v.is_array() => {
                        let flat = |v: &toml::Value| v.to_string().replace(".0", "");
                        assert_eq!(flat(&v), flat(&back), "{path}");
                    }
                    _ => assert_eq!(v, back, "{path}"),
                }
            }
        }
    }

    #[test]
    fn a_required_key_is_required_and_an_optional_one_is_not() {
        let nominal: toml::Table = NOMINAL_TOML.parse().unwrap();
        for k in KEYS {
            let parts: Vec<&str> = k.path.split('.').collect();
            let mut t = nominal.clone();
            let mut slot = Some(&mut t);
            for p in &parts[..parts.len() - 1] {
                slot = slot
                    .and_then(|t| t.get_mut(*p))
                    .and_then(|v| v.as_table_mut());
            }
            let Some(slot) = slot else {
                continue; // a table the nominal file does not have
            };
            if slot.remove(*parts.last().unwrap()).is_none() {
                continue;
            }
            let parsed = Scenario::from_toml("x.toml", &toml::to_string(&t).unwrap());
            match (k.required, parsed) {
                (true, Ok(_)) => panic!("{} is required but the file loads without it", k.path),
                (false, Err(e)) if !k.path.starts_with("stiffness.") => {
                    panic!("{} is optional but the file fails without it: {e}", k.path)
                }
                _ => {}
            }
        }
    }

    #[test]
    fn the_registry_ranges_are_the_ones_the_validation_applies() {
        // Just outside each fixed range is refused, naming the key; just
        // inside is accepted.
        let s = Scenario::nominal();
        for k in KEYS {
            let keys::Allowed::Range { lo, hi, .. } = k.allowed else {
                continue;
            };
            let leaf = k.path.rsplit('.').next().unwrap();
            if k.ty.name().contains('[') && !NOMINAL_TOML.contains(&format!("{leaf} =")) {
                continue; // an element of an array the nominal file does not have
            }
            let path = match k.ty {
                KeyType::FloatMatrix(..) => format!("{}[0][0]", k.path),
                KeyType::FloatArray(_) | KeyType::FloatList => format!("{}[0]", k.path),
                _ => k.path.to_string(),
            };
            let value = |v: f64| match k.ty {
                KeyType::Integer => toml::Value::Integer(v as i64),
                _ => toml::Value::Float(v),
            };
            let step = if k.ty == KeyType::Integer {
                1.0
            } else {
                1e-6 * (hi - lo)
            };
            // Just outside either end: refused, naming the key.
            for outside in [lo - step, hi + step] {
                let e = s
                    .with_overrides(&[Override::new(&path, value(outside))])
                    .unwrap_err();
                // (An unsigned key's -1 is refused as its type.)
                assert!(
                    matches!(e.kind, ErrorKind::OutOfRange | ErrorKind::WrongType),
                    "{path} = {outside}: {e}"
                );
                assert_eq!(
                    e.key.as_deref().map(|k| k.split('[').next().unwrap()),
                    Some(k.path)
                );
            }
            // Just inside either end: this key does not refuse it (another
            // key that depends on it may, e.g. two housings at one place).
            for inside in [lo, hi] {
                if let Err(e) = s.with_overrides(&[Override::new(&path, value(inside))]) {
                    assert!(
                        e.key.as_deref().map(|k| k.split('[').next().unwrap()) != Some(k.path)
                            || e.kind != ErrorKind::OutOfRange,
                        "{path} = {inside} is inside its range: {e}"
                    );
                }
            }
        }
    }
}
