//! Twin of `simd::gather_rows16`: the record words by lane, one at a time.

/// Lane i of row w is word w of `table[idx[i]]`.
pub fn gather_rows16<const L: usize>(table: &[[u32; 16]], idx: &[u32; L]) -> [[u32; L]; 16] {
    let mut out = [[0u32; L]; 16];
    for (i, &k) in idx.iter().enumerate() {
        for (w, row) in out.iter_mut().enumerate() {
            row[i] = table[k as usize][w];
        }
    }
    out
}
