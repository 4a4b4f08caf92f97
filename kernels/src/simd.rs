//! The only module that names `wide`. Everything else speaks `Vf` (f32 lanes), `Vu` (u32
//! lanes), `Vi` (i32 lanes), `Vb` (a lane mask) and `LANES`.
//!
//! The width is a build decision: `wide` selects AVX-512 code only when the build enables
//! `avx512f` (e.g. `target-cpu=native` on an AVX-512 machine), AVX2 code when it enables `avx2`,
//! and SSE2 pairs or plain arrays otherwise. `LANES` follows: 16 with AVX-512 (unless the
//! `lanes8` feature asks for 8), else 8. Every kernel is written once against these aliases and
//! is tested at each width CI builds (native, x86-64-v3, x86-64 baseline, `lanes8`).
//!
//! Masks follow `wide`'s convention: a lane is true when all its bits are set. A mask of f32
//! lanes and one of u32 lanes are the same bits; `mask_u`/`mask_f` reinterpret between them.

#[cfg(all(target_feature = "avx512f", not(feature = "lanes8")))]
mod width {
    pub type Vf = wide::f32x16;
    pub type Vu = wide::u32x16;
    pub type Vi = wide::i32x16;
    pub const LANES: usize = 16;
}

#[cfg(not(all(target_feature = "avx512f", not(feature = "lanes8"))))]
mod width {
    pub type Vf = wide::f32x8;
    pub type Vu = wide::u32x8;
    pub type Vi = wide::i32x8;
    pub const LANES: usize = 8;
}

pub use width::{Vf, Vi, Vu, LANES};

/// A lane mask over f32 lanes: all bits set = true, all clear = false.
pub type Vb = Vf;

/// Which instruction set the lane types were compiled for (for reports and start-up checks).
pub const ISA: &str = if cfg!(target_feature = "avx512f") {
    "avx512"
} else if cfg!(target_feature = "avx2") {
    "avx2"
} else if cfg!(target_feature = "sse2") {
    "sse2"
} else {
    "scalar"
};

/// All lanes true.
#[inline(always)]
pub fn mask_all() -> Vb {
    Vf::splat(f32::from_bits(u32::MAX))
}

/// All lanes false.
#[inline(always)]
pub fn mask_none() -> Vb {
    Vf::splat(0.0)
}

/// Lanes `0..n` true, the rest false (`n` may exceed LANES).
#[inline(always)]
pub fn mask_first(n: usize) -> Vb {
    let idx = lane_index();
    mask_f(idx.simd_lt(Vu::splat(n.min(LANES) as u32)))
}

/// A mask from a bool per lane.
#[inline(always)]
pub fn mask_from_bools(b: [bool; LANES]) -> Vb {
    let mut a = [0u32; LANES];
    for (o, &x) in a.iter_mut().zip(b.iter()) {
        *o = if x { u32::MAX } else { 0 };
    }
    f_from_bits(Vu::new(a))
}

/// One bit per lane (bit i = lane i).
#[inline(always)]
pub fn bits(m: Vb) -> u32 {
    m.to_bitmask()
}

/// Whether lane `i` of a mask is true.
#[inline(always)]
pub fn lane_true(m: Vb, i: usize) -> bool {
    (bits(m) >> i) & 1 == 1
}

/// Reinterpret an f32-lane mask as a u32-lane mask (same bits).
#[inline(always)]
pub fn mask_u(m: Vb) -> Vu {
    wide::bytemuck::cast(m)
}

/// Reinterpret a u32-lane mask as an f32-lane mask (same bits).
#[inline(always)]
pub fn mask_f(m: Vu) -> Vb {
    wide::bytemuck::cast(m)
}

/// The bits of each f32 lane as u32.
#[inline(always)]
pub fn to_bits(v: Vf) -> Vu {
    wide::bytemuck::cast(v)
}

/// f32 lanes from their bits.
#[inline(always)]
pub fn f_from_bits(v: Vu) -> Vf {
    wide::bytemuck::cast(v)
}

/// u32 lanes reinterpreted as i32 lanes (same bits).
#[inline(always)]
pub fn u_as_i(v: Vu) -> Vi {
    wide::bytemuck::cast(v)
}

/// i32 lanes reinterpreted as u32 lanes (same bits).
#[inline(always)]
pub fn i_as_u(v: Vi) -> Vu {
    wide::bytemuck::cast(v)
}

/// 0, 1, 2, … LANES-1.
#[inline(always)]
pub fn lane_index() -> Vu {
    let mut a = [0u32; LANES];
    for (i, o) in a.iter_mut().enumerate() {
        *o = i as u32;
    }
    Vu::new(a)
}

/// Load LANES f32 from the front of `s` (panics if `s` is shorter: queues are padded).
#[inline(always)]
pub fn load(s: &[f32]) -> Vf {
    let a: [f32; LANES] = s[..LANES].try_into().expect("slice shorter than LANES");
    Vf::new(a)
}

/// Load LANES u32 from the front of `s`.
#[inline(always)]
pub fn load_u(s: &[u32]) -> Vu {
    let a: [u32; LANES] = s[..LANES].try_into().expect("slice shorter than LANES");
    Vu::new(a)
}

/// Store LANES f32 to the front of `s`.
#[inline(always)]
pub fn store(s: &mut [f32], v: Vf) {
    s[..LANES].copy_from_slice(v.as_array());
}

/// Store LANES u32 to the front of `s`.
#[inline(always)]
pub fn store_u(s: &mut [u32], v: Vu) {
    s[..LANES].copy_from_slice(v.as_array());
}

/// Store only the lanes where `m` is true; the others keep what `s` held.
#[inline(always)]
pub fn store_masked(s: &mut [f32], v: Vf, m: Vb) {
    let old = load(s);
    store(s, m.select(v, old));
}

/// Store only the u32 lanes where `m` is true.
#[inline(always)]
pub fn store_masked_u(s: &mut [u32], v: Vu, m: Vb) {
    let old = load_u(s);
    store_u(s, mask_u(m).select(v, old));
}

/// Lane `i` of `v`.
#[inline(always)]
pub fn lane(v: Vf, i: usize) -> f32 {
    v.as_array()[i]
}

/// Lane `i` of `v`.
#[inline(always)]
pub fn lane_u(v: Vu, i: usize) -> u32 {
    v.as_array()[i]
}

/// Words in a gathered record: 64 bytes, one cache line.
pub const ROW_WORDS: usize = 16;

/// A 16-word record of a table that lanes gather from by index; `align(64)` makes each record
/// exactly one cache line. Words are raw bits: f32 fields go through [`f_from_bits`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[repr(C, align(64))]
pub struct Row16(pub [u32; ROW_WORDS]);

/// Gather LANES records by index: lane i of `out[w]` is word w of `table[idx[i]]`.
///
/// Each record is read as two 8-word vectors and every 8 × 8 block (8 lanes × 8 words) is
/// transposed in registers (`wide`'s `u32x8::transpose`: 24 shuffles on AVX2, a scalar copy on
/// the SSE2/array fallback); at 16 lanes the two 8-lane halves of each word are joined. The
/// alternative, one scalar store per word and lane into a stack array followed by vector loads,
/// stalls: a vector load that spans several smaller pending stores cannot be forwarded from
/// them and waits until they retire.
///
/// Panics if an index is out of bounds (callers map inactive lanes to a valid row).
#[inline(always)]
pub fn gather_rows16(table: &[Row16], idx: &[u32; LANES]) -> [Vu; ROW_WORDS] {
    let blocks = gather_rows16_blocks::<{ LANES / 8 }>(table, idx);
    // [u32x8; LANES / 8] and Vu have the same lanes in the same memory order.
    core::array::from_fn(|w| wide::bytemuck::cast(blocks[w]))
}

/// `gather_rows16` as `B` blocks of 8 lanes per word (lanes 8b .. 8b + 8 of word w in
/// `out[w][b]`), for any `B` whatever the build's width, so that the 16-lane composition is
/// tested on 8-lane machines too. `idx` holds 8·B indices.
#[inline(always)]
fn gather_rows16_blocks<const B: usize>(
    table: &[Row16],
    idx: &[u32],
) -> [[wide::u32x8; B]; ROW_WORDS] {
    use wide::u32x8;
    let half = |i: usize, h: usize| -> u32x8 {
        let r = &table[idx[i] as usize];
        let a: [u32; 8] = r.0[8 * h..8 * h + 8].try_into().expect("8 words");
        u32x8::new(a)
    };
    // t[b][h][w]: word 8h + w of lanes 8b .. 8b + 8.
    let t: [[[u32x8; 8]; 2]; B] = core::array::from_fn(|b| {
        core::array::from_fn(|h| u32x8::transpose(core::array::from_fn(|i| half(8 * b + i, h))))
    });
    core::array::from_fn(|w| core::array::from_fn(|b| t[b][w / 8][w % 8]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_follow_the_build() {
        let expect = if cfg!(all(target_feature = "avx512f", not(feature = "lanes8"))) {
            16
        } else {
            8
        };
        assert_eq!(LANES, expect);
        assert_eq!(std::mem::size_of::<Vf>(), LANES * 4);
    }

    #[test]
    fn masks_round_trip() {
        for n in 0..=LANES + 1 {
            let m = mask_first(n);
            assert_eq!(bits(m), ((1u64 << n.min(LANES)) - 1) as u32);
            for i in 0..LANES {
                assert_eq!(lane_true(m, i), i < n);
            }
            assert_eq!(bits(mask_f(mask_u(m))), bits(m));
        }
        assert_eq!(bits(mask_all()), ((1u64 << LANES) - 1) as u32);
        assert_eq!(bits(mask_none()), 0);
        let mut b = [false; LANES];
        b[1] = true;
        b[LANES - 1] = true;
        assert_eq!(bits(mask_from_bools(b)), 2 | (1 << (LANES - 1)));
    }

    /// The gather against its scalar twin, bit for bit: random words (any bit pattern, NaNs
    /// included), repeated indices, the first and last row, at whatever width this build has.
    #[test]
    fn gather_rows16_matches_twin() {
        let mut state = 0x5eed_0016_u64;
        let mut next = || crate::rng::splitmix64(&mut state);
        let n = 257;
        let table: Vec<Row16> = (0..n)
            .map(|_| Row16(core::array::from_fn(|_| next() as u32)))
            .collect();
        let words: Vec<[u32; ROW_WORDS]> = table.iter().map(|r| r.0).collect();
        for round in 0..2000 {
            let idx: [u32; LANES] = core::array::from_fn(|i| match (round + i) % 7 {
                0 => 0,
                1 => n as u32 - 1,
                2 => (round % n) as u32,
                _ => (next() % n as u64) as u32,
            });
            let got = gather_rows16(&table, &idx);
            let want = crate::reference::gather::gather_rows16(&words, &idx);
            for w in 0..ROW_WORDS {
                assert_eq!(got[w].to_array(), want[w], "word {w}, indices {idx:?}");
            }
            // The 16-lane composition (two 8-lane blocks per word), at any build width.
            let idx16: [u32; 16] =
                core::array::from_fn(|i| (idx[i % LANES] + (i / LANES) as u32) % n as u32);
            let got16 = gather_rows16_blocks::<2>(&table, &idx16);
            let want16 = crate::reference::gather::gather_rows16(&words, &idx16);
            for w in 0..ROW_WORDS {
                let lanes: Vec<u32> = got16[w].iter().flat_map(|b| b.to_array()).collect();
                assert_eq!(lanes, want16[w], "16 lanes, word {w}, indices {idx16:?}");
            }
        }
    }

    #[test]
    fn masked_store_keeps_inactive_lanes() {
        let mut s = [7.0f32; LANES];
        store_masked(&mut s, Vf::splat(1.0), mask_first(3));
        for (i, &x) in s.iter().enumerate() {
            assert_eq!(x, if i < 3 { 1.0 } else { 7.0 });
        }
        let mut u = [9u32; LANES];
        store_masked_u(&mut u, Vu::splat(2), mask_first(1));
        assert_eq!(u[0], 2);
        assert!(u[1..].iter().all(|&x| x == 9));
    }
}
