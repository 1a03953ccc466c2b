//! Numbers and names as error messages show them. The root crate every
//! dfacs crate that refuses values depends on, so all messages agree.

/// `x` for a message: shortest round-trip decimal (`0.25`, `2000`) for
/// 1e-3 <= |x| < 1e6 and zero, `{:e}` otherwise (`1e-300`, `5e-6`,
/// `2.5e9`), never hundreds of digits; `NaN`, `inf` as Rust writes them.
pub fn shown(x: f64) -> String {
    let m = x.abs();
    if x == 0.0 || !x.is_finite() || (1e-3..1e6).contains(&m) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// The longest text a message echoes of a name or value it did not make.
pub const ECHO_MAX_CHARS: usize = 80;

/// `text` cut to its first [`ECHO_MAX_CHARS`] characters with `...` when
/// longer: a key or value echoed from a file or a flag stays readable.
pub fn echoed(text: &str) -> String {
    match text.char_indices().nth(ECHO_MAX_CHARS) {
        Some((end, _)) => format!("{}... ({} bytes)", &text[..end], text.len()),
        None => text.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiny_and_huge_numbers_are_in_exponent_form() {
        assert_eq!(shown(1e-300), "1e-300");
        assert_eq!(shown(5e-6), "5e-6");
        assert_eq!(shown(-2.5e9), "-2.5e9");
        assert_eq!(shown(1e6), "1e6");
        assert_eq!(shown(999999.5), "999999.5");
        assert_eq!(shown(0.001), "0.001");
        assert_eq!(shown(0.25), "0.25");
        assert_eq!(shown(2000.0), "2000");
        assert_eq!(shown(0.0), "0");
        assert_eq!(shown(f64::NAN), "NaN");
        assert_eq!(shown(f64::NEG_INFINITY), "-inf");
        assert_eq!(shown(f64::MAX), "1.7976931348623157e308");
    }

    #[test]
    fn long_echoes_are_cut() {
        assert_eq!(echoed("mass_kg"), "mass_kg");
        let long = "k".repeat(1_000_000);
        let cut = echoed(&long);
        assert!(cut.starts_with(&"k".repeat(ECHO_MAX_CHARS)));
        assert!(cut.ends_with("... (1000000 bytes)"), "{cut}");
        assert!(cut.len() < 120);
        // Cut at a character boundary.
        assert!(echoed(&"é".repeat(100)).starts_with(&"é".repeat(80)));
    }
}
