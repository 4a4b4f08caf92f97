//! Scalar twin of `rng.rs`, written independently: 64-bit arithmetic with explicit masking
//! instead of wrapping u32 operations, and the key words folded from an array. Tests compare it
//! with the kernels bit for bit.

const MASK32: u64 = 0xffff_ffff;

/// lowbias32 (C. Wellons, hash-prospector) in u64 arithmetic, truncated to 32 bits per step.
fn lowbias32_u64(x: u32) -> u32 {
    let mut x = x as u64;
    x ^= x >> 16;
    x = (x * 0x7feb_352d) & MASK32;
    x ^= x >> 15;
    x = (x * 0x846c_a68b) & MASK32;
    x ^= x >> 16;
    x as u32
}

/// The 32-bit hash of the key (seed, pixel, sample, bounce, dim).
pub fn hash_ref(seed: u32, pixel: u32, sample: u32, bounce: u32, dim: u32) -> u32 {
    let start = lowbias32_u64(seed ^ 0x9e37_79b9);
    [pixel, sample, bounce, dim]
        .iter()
        .fold(start, |h, &w| lowbias32_u64(h ^ w))
}

/// The uniform number in [0, 1): floor(hash / 2^8) / 2^24, computed in f64 (exact) and then
/// narrowed (exact too: a 24-bit integer times a power of two).
pub fn uniform_ref(seed: u32, pixel: u32, sample: u32, bounce: u32, dim: u32) -> f32 {
    let h = hash_ref(seed, pixel, sample, bounce, dim) as f64;
    ((h / 256.0).floor() / 16_777_216.0) as f32
}
