//! Helpers shared by the tests and the bench (`#[path]`-included there).

#![allow(dead_code, reason = "each includer uses a different subset")]

use std::f64::consts::TAU;

/// Deterministic uniform numbers in [0, 1): SplitMix64.
pub fn uniform_source(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Deterministic standard normal noise: SplitMix64 + Box-Muller.
pub fn noise(n: usize, seed: u64) -> Vec<f64> {
    let mut uniform = uniform_source(seed);
    (0..n)
        .map(|_| {
            let u1 = 1.0 - uniform(); // (0, 1]
            let u2 = uniform();
            (-2.0 * u1.ln()).sqrt() * (TAU * u2).cos()
        })
        .collect()
}
