//! Counter-based random numbers: 32 bits are a pure function of the key
//! (seed, pixel, sample, bounce, dimension), so any thread, tile order or machine split draws
//! the same numbers (DESIGN.md, "generate").
//!
//! The hash is Chris Wellons' "lowbias32" (hash-prospector, 2020: `x ^= x >> 16; x *= 0x7feb352d;
//! x ^= x >> 15; x *= 0x846ca68b; x ^= x >> 16`), an invertible 32-bit finaliser found by search
//! for low avalanche bias (about 0.17 in the author's metric). Changed from the published
//! form: it is chained over the key words, `h = lowbias32(h ^ word)`, starting from
//! `lowbias32(seed ^ KEY_START)`. Each step is a bijection of `h ^ word`, so for fixed other words
//! distinct values of any one word give distinct outputs, and the all-zero key does not hit the
//! hash's fixed point 0 -> 0.

use crate::simd::{u_as_i, Vf, Vu};

/// Mixed into the seed so the all-zero key is not lowbias32's fixed point (2^32 / golden ratio).
pub const KEY_START: u32 = 0x9e37_79b9;

const M1: u32 = 0x7feb_352d;
const M2: u32 = 0x846c_a68b;

/// One lowbias32 round (scalar).
#[inline(always)]
fn mix1(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(M1);
    x ^= x >> 15;
    x = x.wrapping_mul(M2);
    x ^ (x >> 16)
}

/// One lowbias32 round on every lane (`*` on `Vu` keeps the low 32 bits, like `wrapping_mul`).
#[inline(always)]
fn mix(mut x: Vu) -> Vu {
    x ^= x.unbounded_shr_scalar(16);
    x *= Vu::splat(M1);
    x ^= x.unbounded_shr_scalar(15);
    x *= Vu::splat(M2);
    x ^ x.unbounded_shr_scalar(16)
}

/// Scalar: 32 random bits for the key.
#[inline]
pub fn hash_key(seed: u32, pixel: u32, sample: u32, bounce: u32, dim: u32) -> u32 {
    let mut h = mix1(seed ^ KEY_START);
    h = mix1(h ^ pixel);
    h = mix1(h ^ sample);
    h = mix1(h ^ bounce);
    mix1(h ^ dim)
}

/// LANES at once (keys per lane). Equals [`hash_key`] lane by lane, bit for bit.
#[inline]
pub fn hash_lanes(seed: u32, pixel: Vu, sample: Vu, bounce: Vu, dim: u32) -> Vu {
    // The seed word is the same in every lane: hash it once.
    let h = Vu::splat(mix1(seed ^ KEY_START));
    let h = mix(h ^ pixel);
    let h = mix(h ^ sample);
    let h = mix(h ^ bounce);
    mix(h ^ Vu::splat(dim))
}

/// 32 random bits to a uniform f32 in [0, 1): the top 24 bits times 2^-24. Every value is a
/// multiple of 2^-24, exactly representable, and the largest is 1 - 2^-24 (never 1.0).
#[inline(always)]
pub fn unit_from_bits(bits: Vu) -> Vf {
    // (bits >> 8) < 2^24 fits i32 and converts to f32 exactly.
    u_as_i(bits.unbounded_shr_scalar(8)).round_float() * Vf::splat(TWO_POW_M24)
}

/// Scalar [`unit_from_bits`].
#[inline(always)]
pub fn unit_from_bits1(bits: u32) -> f32 {
    (bits >> 8) as f32 * TWO_POW_M24
}

/// 2^-24, written by its bits so no decimal rounding is involved.
const TWO_POW_M24: f32 = f32::from_bits((127 - 24) << 23);

/// Uniform f32 in [0, 1): top 24 bits × 2^-24 (never returns 1.0).
#[inline]
pub fn uniform_lanes(seed: u32, pixel: Vu, sample: Vu, bounce: Vu, dim: u32) -> Vf {
    unit_from_bits(hash_lanes(seed, pixel, sample, bounce, dim))
}

/// Scalar [`uniform_lanes`].
#[inline]
pub fn uniform(seed: u32, pixel: u32, sample: u32, bounce: u32, dim: u32) -> f32 {
    unit_from_bits1(hash_key(seed, pixel, sample, bounce, dim))
}

// ---------------------------------------------------------------------------------------------
// The same hash, split where the key words change at different rates. A path's (seed, pixel,
// sample) is fixed for its whole life, and a vertex's bounce for all its dimensions, so the
// renderer hashes the prefix once per path and the bounce once per vertex. Because the chain
// is `h = lowbias32(h ^ word)` word by word, stopping after any word and resuming later gives
// exactly [`hash_key`] (tests/rng_sampling.rs proves it bit for bit); these are not a second
// hash, only the first one in parts.

/// The chain state after (seed, pixel, sample): 3 of the 5 rounds of [`hash_key`].
#[inline]
pub fn hash_prefix(seed: u32, pixel: u32, sample: u32) -> u32 {
    mix1(mix1(mix1(seed ^ KEY_START) ^ pixel) ^ sample)
}

/// One more key word: `lowbias32(h ^ word)`. `hash_step(hash_step(hash_prefix(s, p, k), b), d)`
/// equals `hash_key(s, p, k, b, d)`.
#[inline]
pub fn hash_step(h: u32, word: u32) -> u32 {
    mix1(h ^ word)
}

/// The two last words at once: `hash_continue(hash_prefix(s, p, k), b, d) == hash_key(s, p, k,
/// b, d)`.
#[inline]
pub fn hash_continue(prefix: u32, bounce: u32, dim: u32) -> u32 {
    hash_step(hash_step(prefix, bounce), dim)
}

/// [`hash_prefix`] on every lane (the seed word is shared: hashed once).
#[inline]
pub fn hash_prefix_lanes(seed: u32, pixel: Vu, sample: Vu) -> Vu {
    let h = Vu::splat(mix1(seed ^ KEY_START));
    mix(mix(h ^ pixel) ^ sample)
}

/// [`hash_step`] on every lane.
#[inline]
pub fn hash_step_lanes(h: Vu, word: Vu) -> Vu {
    mix(h ^ word)
}

/// A uniform f32 in [0, 1) for the last key word `dim`, from the chain state `h` after the
/// bounce word: `uniform_dim_lanes(hash_step_lanes(prefix, bounce), d)` equals
/// `uniform_lanes(seed, pixel, sample, bounce, d)` lane by lane, bit for bit.
#[inline]
pub fn uniform_dim_lanes(h: Vu, dim: u32) -> Vf {
    unit_from_bits(mix(h ^ Vu::splat(dim)))
}

/// One step of SplitMix64 (Steele, Lea & Flood 2014): advance `state` and return 64 mixed bits.
/// The fixed-seed input generator of the tests and benches (not the renderer's sampler, which is
/// the counter-based hash above).
#[inline]
pub fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
