//! Owen-scrambled Sobol points, padded by pairs: the low-discrepancy sampler (issue 15 item 1).
//!
//! Every number is a pure function of (seed, pixel, sample index, bounce, dimension), like
//! [`crate::rng`]'s independent numbers, so images stay bit-identical for any thread count,
//! tile, wave size or sample range (`--samples A:B` shards merge to the one-run image).
//!
//! Construction (the "padded" scheme of pbrt-v4's `PaddedSobolSampler`, with Burley's index
//! shuffle instead of a permutation that needs the sample count):
//! * A *dimension* (a 1-D number, or a 2-D pair such as the pixel jitter, a light sample or a
//!   BSDF sample) of pixel p at bounce b has its own 32-bit key h: the lowbias32 chain of
//!   (seed, pixel, bounce, dimension), [`crate::rng`]'s hash without the sample word.
//! * The sample index i is shuffled per key: j = N(i, h₀), N the nested uniform (Owen)
//!   scramble of i's bits, each bit flipped by a hash of the bits above it (Burley 2020,
//!   "Practical Hash-based Owen Scrambling", JCGT 9(4), §4: shuffling by scrambling the index).
//!   N maps every aligned block of 2^m indices (such as samples 0..2^m, or a shard starting
//!   at a multiple of 2^m) onto an aligned block of 2^m indices, so the point sets below stay
//!   nets; different keys shuffle differently, which decorrelates one pair from the next.
//! * The point is (S₀(j), S₁(j)), the first two Sobol dimensions (van der Corput, and the one
//!   of the primitive polynomial x + 1 with m₁ = 1, whose generator matrix is Pascal's triangle
//!   mod 2), a (0, 2)-sequence: any aligned block of 2^m points is a (0, m, 2)-net.
//! * Each coordinate is Owen-scrambled with its own seed h₁, h₂ by the Laine–Karras style hash
//!   (Burley 2020, listing: `x += seed; x ^= x·0x6c50b47c; x ^= x·0xb82f1e52;
//!   x ^= x·0xc7afe638; x ^= x·0x8d22f6e6` on the bit-reversed value). Every step only flips
//!   a bit as a function of the bits below it (an add carries upwards, a product with an even
//!   constant only reaches higher bits), so on the reversed value it is a nested uniform
//!   scramble: elementary intervals go to elementary intervals and nets stay nets.
//!
//! A 1-D dimension is the first coordinate of the same construction. The scalar twin is
//! `reference::sobol` (tests/sobol.rs in this crate compares them bit for bit).

use crate::simd::{Vf, Vu};

const KEY_START: u32 = crate::rng::KEY_START;

/// Salts of the three seeds derived from a dimension's key (index shuffle, coordinate 0,
/// coordinate 1): distinct odd words.
pub const SALT_INDEX: u32 = 0x6a09_e667;
pub const SALT_X: u32 = 0xbb67_ae85;
pub const SALT_Y: u32 = 0x3c6e_f372;

/// The Laine–Karras multipliers (Burley 2020). All even: a product only reaches higher bits.
const LK: [u32; 4] = [0x6c50_b47c, 0xb82f_1e52, 0xc7af_e638, 0x8d22_f6e6];

#[inline(always)]
fn mix1(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^ (x >> 16)
}

#[inline(always)]
fn mix(mut x: Vu) -> Vu {
    x ^= x.unbounded_shr_scalar(16);
    x *= Vu::splat(0x7feb_352d);
    x ^= x.unbounded_shr_scalar(15);
    x *= Vu::splat(0x846c_a68b);
    x ^ x.unbounded_shr_scalar(16)
}

/// Reverse the 32 bits of every lane (five swaps of halves, quarters, ...).
#[inline(always)]
pub fn reverse_bits_lanes(x: Vu) -> Vu {
    let swap = |x: Vu, s: u32, m: u32| {
        let m = Vu::splat(m);
        ((x.unbounded_shr_scalar(s)) & m) | ((x & m).unbounded_shl_scalar(s))
    };
    let x = swap(x, 1, 0x5555_5555);
    let x = swap(x, 2, 0x3333_3333);
    let x = swap(x, 4, 0x0f0f_0f0f);
    let x = swap(x, 8, 0x00ff_00ff);
    swap(x, 16, 0x0000_ffff)
}

/// The Laine–Karras permutation of every lane: bit k of the result is bit k of `x` flipped by
/// a function of bits 0..k of `x` and of `seed`.
#[inline(always)]
pub fn laine_karras_lanes(x: Vu, seed: Vu) -> Vu {
    let mut x = x + seed;
    for c in LK {
        x ^= x * Vu::splat(c);
    }
    x
}

/// Nested uniform scramble of a 32-bit binary fraction (most significant bit = first digit):
/// each digit flipped by a hash of the digits before it. Also the index shuffle (on an index,
/// each bit flipped by a hash of the bits above it).
#[inline(always)]
pub fn nested_scramble_lanes(x: Vu, seed: Vu) -> Vu {
    reverse_bits_lanes(laine_karras_lanes(reverse_bits_lanes(x), seed))
}

/// Pascal's matrix mod 2 times the bit vector of `j` (bit i of the result is the XOR of the
/// bits k of `j` with i ⊆ k, Lucas' theorem for C(k, i) mod 2): the superset-XOR transform
/// over the five bits of a bit position, one step per bit.
#[inline(always)]
fn pascal_lanes(j: Vu) -> Vu {
    let mut y = j;
    for (s, m) in [
        (1, 0x5555_5555u32),
        (2, 0x3333_3333),
        (4, 0x0f0f_0f0f),
        (8, 0x00ff_00ff),
        (16, 0x0000_ffff),
    ] {
        y ^= y.unbounded_shr_scalar(s) & Vu::splat(m);
    }
    y
}

/// Unscrambled Sobol dimension 0 (van der Corput) of index `j`, as a 32-bit fraction.
#[inline(always)]
pub fn sobol0_lanes(j: Vu) -> Vu {
    reverse_bits_lanes(j)
}

/// Unscrambled Sobol dimension 1 of index `j`, as a 32-bit fraction.
#[inline(always)]
pub fn sobol1_lanes(j: Vu) -> Vu {
    reverse_bits_lanes(pascal_lanes(j))
}

/// The key of a pixel: the lowbias32 chain of (seed, pixel) (the state a path keeps; the
/// bounce and dimension words follow by [`crate::rng::hash_step_lanes`]).
#[inline]
pub fn pixel_key_lanes(seed: u32, pixel: Vu) -> Vu {
    mix(Vu::splat(mix1(seed ^ KEY_START)) ^ pixel)
}

/// Scalar [`pixel_key_lanes`].
#[inline]
pub fn pixel_key(seed: u32, pixel: u32) -> u32 {
    mix1(mix1(seed ^ KEY_START) ^ pixel)
}

/// The key of a dimension: `pixel_key` chained with the bounce and dimension words.
#[inline]
pub fn dim_key_lanes(pixel_key: Vu, bounce: Vu, dim: u32) -> Vu {
    mix(mix(pixel_key ^ bounce) ^ Vu::splat(dim))
}

/// The shuffled index of sample `index` for the dimension of key `key`.
#[inline(always)]
fn shuffled(index: Vu, key: Vu) -> Vu {
    nested_scramble_lanes(index, mix(key ^ Vu::splat(SALT_INDEX)))
}

/// The 2-D point (32-bit fractions) of sample `index` for the dimension of key `key`.
#[inline]
pub fn sobol_pair_bits_lanes(index: Vu, key: Vu) -> (Vu, Vu) {
    let j = shuffled(index, key);
    // owen(S0(j)) = reverse(LK(reverse(reverse(j)))) = reverse(LK(j)); likewise for S1.
    let sx = mix(key ^ Vu::splat(SALT_X));
    let sy = mix(key ^ Vu::splat(SALT_Y));
    (
        reverse_bits_lanes(laine_karras_lanes(j, sx)),
        reverse_bits_lanes(laine_karras_lanes(pascal_lanes(j), sy)),
    )
}

/// The 1-D number (32-bit fraction) of sample `index` for the dimension of key `key`: the
/// first coordinate of [`sobol_pair_bits_lanes`].
#[inline]
pub fn sobol_1d_bits_lanes(index: Vu, key: Vu) -> Vu {
    let j = shuffled(index, key);
    reverse_bits_lanes(laine_karras_lanes(j, mix(key ^ Vu::splat(SALT_X))))
}

/// How a vertex draws its random numbers: the independent hash or Owen-scrambled Sobol.
#[derive(Clone, Copy, Debug)]
pub enum VertexDims {
    /// `crate::rng`: the chain state after (seed, pixel, sample, bounce); each dimension adds
    /// its word.
    Independent { h: Vu },
    /// The chain state after (seed, pixel, bounce) and the sample index.
    Sobol { h: Vu, index: Vu },
}

impl VertexDims {
    /// Independent numbers from `prefix` (`rng::hash_prefix_lanes` of (seed, pixel, sample)).
    #[inline]
    pub fn independent(prefix: Vu, bounce: Vu) -> Self {
        Self::Independent {
            h: crate::rng::hash_step_lanes(prefix, bounce),
        }
    }

    /// Sobol numbers from `pixel_key` ([`pixel_key_lanes`]) and the sample index.
    #[inline]
    pub fn sobol(pixel_key: Vu, bounce: Vu, index: Vu) -> Self {
        Self::Sobol {
            h: crate::rng::hash_step_lanes(pixel_key, bounce),
            index,
        }
    }

    /// A uniform number in [0, 1) for dimension `dim`.
    #[inline]
    pub fn get1(&self, dim: u32) -> Vf {
        match *self {
            Self::Independent { h } => crate::rng::uniform_dim_lanes(h, dim),
            Self::Sobol { h, index } => crate::rng::unit_from_bits(sobol_1d_bits_lanes(
                index,
                crate::rng::hash_step_lanes(h, Vu::splat(dim)),
            )),
        }
    }

    /// A point of [0, 1)² for the pair of dimensions `(dim, dim2)` (independent: the two
    /// numbers of those dimensions; Sobol: the 2-D point keyed by `dim`).
    #[inline]
    pub fn get2(&self, dim: u32, dim2: u32) -> (Vf, Vf) {
        match *self {
            Self::Independent { h } => (
                crate::rng::uniform_dim_lanes(h, dim),
                crate::rng::uniform_dim_lanes(h, dim2),
            ),
            Self::Sobol { h, index } => {
                let (x, y) =
                    sobol_pair_bits_lanes(index, crate::rng::hash_step_lanes(h, Vu::splat(dim)));
                (crate::rng::unit_from_bits(x), crate::rng::unit_from_bits(y))
            }
        }
    }
}
