//! ZOH discretisation against scipy's `cont2discrete` on a committed golden
//! case (`tests/golden/make_zoh_golden.py` made `zoh_golden.json`).

use dfacs_dynamics::discrete::zoh;
use nalgebra::DMatrix;

fn matrix(v: &serde_json::Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = serde_json::from_value(v.clone()).unwrap();
    DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

#[test]
fn zoh_matches_scipy_cont2discrete() {
    let text = include_str!("golden/zoh_golden.json");
    let golden: serde_json::Value = serde_json::from_str(text).unwrap();
    let dt = golden["dt_s"].as_f64().unwrap();
    let (ad, bd) = zoh(&matrix(&golden["a"]), &matrix(&golden["b"]), dt);
    for (name, ours, theirs) in [
        ("Ad", ad, matrix(&golden["ad"])),
        ("Bd", bd, matrix(&golden["bd"])),
    ] {
        // Both are Pade-based scaling-and-squaring exponentials of the same
        // block: agreement to a few ulp of the largest entry.
        let err = (&ours - &theirs).amax() / theirs.amax();
        println!("{name}: max relative difference to scipy {err:.2e}");
        assert!(err < 1e-14, "{name}: {err:e}\nours {ours}\nscipy {theirs}");
    }
}
