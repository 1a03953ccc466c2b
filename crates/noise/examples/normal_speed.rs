//! Times the stream generator and the normal sampler (ns per draw).
use dfacs_noise::stream_rng;
use rand::RngCore;
use std::time::Instant;
fn main() {
    let n = 1 << 22;
    let mut v = vec![0.0; n];
    for _ in 0..3 {
        let mut rng = stream_rng(1, 0, "speed");
        let t = Instant::now();
        let mut sum = 0.0;
        for _ in 0..n / 64 {
            rng.fill_normal(&mut v[..64]);
            sum += v[3];
        }
        std::hint::black_box(sum);
        let normal = t.elapsed().as_secs_f64() * 1e9 / n as f64;
        let mut rng = stream_rng(1, 0, "speed");
        let t = Instant::now();
        let mut acc = 0u64;
        for _ in 0..n {
            acc ^= rng.next_u64();
        }
        let bits = t.elapsed().as_secs_f64() * 1e9 / n as f64;
        println!("normal {normal:.2} ns, u64 {bits:.2} ns ({acc} {})", v[7]);
    }
}
