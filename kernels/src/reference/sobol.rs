//! Scalar twin of `sobol.rs`, written from the definitions rather than the fast forms: the
//! Sobol generator matrix of dimension 1 from its direction numbers (primitive polynomial
//! x + 1, m₁ = 1, recurrence m_k = 2·m_{k−1} ⊕ m_{k−1}), the matrix product column by column,
//! bit reversal digit by digit, and u64 arithmetic with explicit masking for the hashes.

const MASK32: u64 = 0xffff_ffff;

/// lowbias32 in u64 arithmetic (as `reference::rng`).
fn lowbias32_u64(x: u32) -> u32 {
    let mut x = x as u64;
    x ^= x >> 16;
    x = (x * 0x7feb_352d) & MASK32;
    x ^= x >> 15;
    x = (x * 0x846c_a68b) & MASK32;
    x ^= x >> 16;
    x as u32
}

/// The digits of `x` in the opposite order, one at a time.
pub fn reverse_ref(x: u32) -> u32 {
    (0..32).fold(0u32, |r, k| r | (((x >> k) & 1) << (31 - k)))
}

/// The 32 columns of Sobol dimension 1's generator matrix as 32-bit fractions: column k is
/// the direction number v_{k+1} = m_{k+1} / 2^{k+1}.
pub fn sobol1_columns_ref() -> [u32; 32] {
    let mut m = [0u64; 33];
    m[1] = 1;
    for k in 2..=32 {
        m[k] = (m[k - 1] << 1) ^ m[k - 1];
    }
    core::array::from_fn(|k| ((m[k + 1] << (32 - (k + 1))) & MASK32) as u32)
}

/// Unscrambled Sobol dimension `dim` (0 or 1) of index `j` as a 32-bit fraction: the XOR of
/// the generator matrix's columns at `j`'s set bits (dimension 0: the identity, column k =
/// 2^(31−k)).
pub fn sobol_ref(j: u32, dim: u32) -> u32 {
    let cols: [u32; 32] = if dim == 0 {
        core::array::from_fn(|k| 1u32 << (31 - k))
    } else {
        sobol1_columns_ref()
    };
    (0..32)
        .filter(|&k| (j >> k) & 1 == 1)
        .fold(0, |v, k| v ^ cols[k])
}

/// The Laine–Karras permutation (Burley 2020) in u64 arithmetic.
pub fn laine_karras_ref(x: u32, seed: u32) -> u32 {
    let mut x = (x as u64 + seed as u64) & MASK32;
    for c in [0x6c50_b47cu64, 0xb82f_1e52, 0xc7af_e638, 0x8d22_f6e6] {
        x ^= (x * c) & MASK32;
    }
    x as u32
}

/// Owen scramble of a 32-bit fraction (and the index shuffle): reverse, permute, reverse.
pub fn nested_scramble_ref(x: u32, seed: u32) -> u32 {
    reverse_ref(laine_karras_ref(reverse_ref(x), seed))
}

/// The key of dimension `dim` at `bounce` of `pixel`: lowbias32 chained over
/// (seed, pixel, bounce, dim).
pub fn dim_key_ref(seed: u32, pixel: u32, bounce: u32, dim: u32) -> u32 {
    let start = lowbias32_u64(seed ^ 0x9e37_79b9);
    [pixel, bounce, dim]
        .iter()
        .fold(start, |h, &w| lowbias32_u64(h ^ w))
}

/// The 2-D point (32-bit fractions) of sample `index` of pixel `pixel`, dimension `dim` at
/// `bounce`: shuffle the index, take Sobol dimensions 0 and 1, Owen-scramble each.
pub fn sobol_pair_ref(seed: u32, pixel: u32, index: u32, bounce: u32, dim: u32) -> (u32, u32) {
    let key = dim_key_ref(seed, pixel, bounce, dim);
    let j = nested_scramble_ref(index, lowbias32_u64(key ^ 0x6a09_e667));
    (
        nested_scramble_ref(sobol_ref(j, 0), lowbias32_u64(key ^ 0xbb67_ae85)),
        nested_scramble_ref(sobol_ref(j, 1), lowbias32_u64(key ^ 0x3c6e_f372)),
    )
}

/// The 1-D number: the pair's first coordinate.
pub fn sobol_1d_ref(seed: u32, pixel: u32, index: u32, bounce: u32, dim: u32) -> u32 {
    sobol_pair_ref(seed, pixel, index, bounce, dim).0
}
