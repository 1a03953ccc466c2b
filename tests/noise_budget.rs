//! The closed loop driven by every scenario noise source reproduces, within
//! statistical error, the exact frequency-domain budget
//! `S_out(f) = sum_k |H_k(e^{j 2 pi f dt})|^2 S_k(f)`, with `S_k` the exact
//! discrete PSD each generator reports and `H_k` the closed loop's response
//! from noise input k. This ties the noise crate, the stepping engine and
//! the frequency response together: a sign, scale or ordering slip in any of
//! them shows up as a decade-wide bias.

use dfacs_dynamics::{ClosedLoop, OutputSink, ScenarioDrive, SinkError, Stepper};
use dfacs_geometry::SchemeKind;
use dfacs_noise::{CornerNoise, Detrend, Welch, WelchConfig, Window};
use dfacs_scenario::Scenario;
use nalgebra::DMatrix;

/// Keeps the selected outputs after a settling time.
struct Series {
    skip: u64,
    data: Vec<Vec<f64>>,
}

impl OutputSink for Series {
    fn accept(&mut self, step: u64, y: &DMatrix<f64>) -> Result<(), SinkError> {
        if step >= self.skip {
            for (i, d) in self.data.iter_mut().enumerate() {
                d.push(y[(i, 0)]);
            }
        }
        Ok(())
    }
}

#[test]
fn noise_driven_spectra_match_the_exact_budget() {
    let scenario = Scenario::nominal();
    let cl = ClosedLoop::new(&scenario, SchemeKind::Optimal).unwrap();
    let outputs = ["F_y1", "tm1_y", "N_z2", "x1_ifo"];
    let mut source = ScenarioDrive::new(&cl, &scenario, 11, 0, 1, false).unwrap();
    // 2^18 samples kept after 2e4 steps (2000 s) of settling from rest.
    let skip = 20_000;
    let kept = 1 << 18;
    let mut series = Series {
        skip,
        data: vec![Vec::with_capacity(kept); outputs.len()],
    };
    Stepper::new(&cl, &outputs, 1)
        .unwrap()
        .run(skip + kept as u64, &mut source, &mut series)
        .unwrap();

    let fs = scenario.simulation().dfacs_rate_hz;
    let mut config = WelchConfig::new(Window::BlackmanHarris92, 8192);
    config.detrend = Detrend::Linear;
    let welch = Welch::new(config, fs).unwrap();
    let out_idx: Vec<usize> = outputs.iter().map(|n| cl.output(n).unwrap()).collect();
    let spectra: Vec<_> = series
        .data
        .iter()
        .map(|x| welch.estimate(x).unwrap())
        .collect();
    let freqs = &spectra[0].freq_hz;
    // The exact discrete PSD of every generator, and its input index.
    let f_low = scenario.simulation().noise_low_freq_limit_hz;
    let generators: Vec<(usize, CornerNoise)> = scenario
        .noise()
        .channels(false)
        .into_iter()
        .filter_map(|ch| {
            let gen = dfacs_dynamics::generator(&ch, fs, f_low).unwrap()?;
            Some((cl.input(&ch.source.input_name()).unwrap(), gen))
        })
        .collect();
    let noise_inputs: Vec<usize> = generators.iter().map(|(i, _)| *i).collect();
    // Band: the bins the estimator marks valid (BH92: from bin 8, 9.8 mHz,
    // clear of main-lobe leakage of the red power below) up to 0.4 x Nyquist.
    let bins: Vec<usize> = (0..freqs.len())
        .filter(|&k| freqs[k] >= 5e-3 && freqs[k] <= 0.4 * 0.5 * fs && spectra[0].valid[k])
        .collect();
    for (o, name) in outputs.iter().enumerate() {
        let spectrum = &spectra[o];
        let (lo, hi) = spectrum.confidence_interval(0.99);
        let mut outside = 0usize;
        let mut decades: Vec<(f64, f64, usize)> = Vec::new();
        for &k in &bins {
            let f = freqs[k];
            let h = cl.frequency_response(&noise_inputs, &[out_idx[o]], f);
            let predicted: f64 = generators
                .iter()
                .enumerate()
                .map(|(j, (_, gen))| h[(0, j)].norm_sqr() * gen.psd(f))
                .sum();
            if predicted < lo[k] || predicted > hi[k] {
                outside += 1;
            }
            // Decades counted from the first tested bin, so none is a sliver.
            let decade = (f / freqs[bins[0]]).log10().floor();
            let db = 10.0 * (spectrum.psd[k] / predicted).log10();
            match decades.iter_mut().find(|d| d.0 == decade) {
                Some(d) => {
                    d.1 += db;
                    d.2 += 1;
                }
                None => decades.push((decade, db, 1)),
            }
        }
        // Chance: 1 % of bins expected outside the 99 % band; BH92 bins are
        // correlated over about 2 bins, which doubles the count's variance.
        // Allow the mean plus 4 standard deviations of that inflated binomial.
        let n = bins.len() as f64;
        let bound = n * 0.01 + 4.0 * (2.0 * n * 0.01 * 0.99).sqrt();
        println!(
            "{name}: {outside} of {} bins outside the 99 % band (bound {bound:.1})",
            bins.len()
        );
        for (decade, sum, count) in &decades {
            let mean = sum / *count as f64;
            let start = freqs[bins[0]] * 10f64.powf(*decade);
            println!("  decade from {start:.4} Hz: mean {mean:+.3} dB over {count} bins");
            assert!(
                mean.abs() < 0.5,
                "{name}: decade from {start} Hz off by {mean} dB"
            );
        }
        assert!(
            (outside as f64) <= bound,
            "{name}: {outside} bins outside, bound {bound}"
        );
    }
}
