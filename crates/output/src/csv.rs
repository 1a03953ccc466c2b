//! CSV column names that numpy and pandas read as identifiers.
//!
//! A column is named by its parts, outermost first (scheme, test mass,
//! output, case): `optimal_no_lever__F_y1`, `simple__tm1__C_xz__degraded`,
//! `param__geometry_opening_angle_deg`, `tm1_x__p50`. Within a part every
//! run of characters other than ASCII letters and digits (underscores
//! included) becomes one `_`, none at either end; parts are joined by `__`,
//! which no part then contains, so the parts can be split back. Each part
//! must hold a letter or a digit.
//! `numpy.genfromtxt(..., names=True)` and `pandas.read_csv` keep such a
//! name unchanged.

/// The column name of `parts`, as the module describes.
pub fn column_name(parts: &[&str]) -> String {
    parts
        .iter()
        .map(|part| {
            let mut clean = String::with_capacity(part.len());
            for c in part.chars() {
                if c.is_ascii_alphanumeric() {
                    clean.push(c);
                } else if !clean.is_empty() && !clean.ends_with('_') {
                    clean.push('_');
                }
            }
            let clean = clean.trim_end_matches('_').to_string();
            debug_assert!(
                !clean.is_empty(),
                "column part `{part}` has no letter or digit"
            );
            clean
        })
        .collect::<Vec<_>>()
        .join("__")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_identifiers_that_split_back_into_their_parts() {
        for (parts, name) in [
            (&["optimal-no-lever", "F_y1"][..], "optimal_no_lever__F_y1"),
            (
                &["simple", "tm1", "C_xz", "degraded"],
                "simple__tm1__C_xz__degraded",
            ),
            (
                &["param", "noise.thrust.force_floor_n_per_sqrt_hz[0]"],
                "param__noise_thrust_force_floor_n_per_sqrt_hz_0",
            ),
            (
                &["metric", "crosstalk:tm1_at_30_mhz"],
                "metric__crosstalk_tm1_at_30_mhz",
            ),
            (&["tm1_x", "p50"], "tm1_x__p50"),
            (&["a__b"], "a_b"),
        ] {
            assert_eq!(column_name(parts), name);
            assert!(name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'));
            assert_eq!(name.split("__").count(), parts.len(), "{name}");
        }
    }
}
