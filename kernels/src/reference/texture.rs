//! Scalar twin of `texture`, in f64.

/// `texture::checkerboard` for one point: `map` rows applied to (u, v, 1), then the same
/// square rule. Returns true for colour 0.
pub fn checkerboard_ref(u: f64, v: f64, map: [[f64; 3]; 2]) -> bool {
    let su = map[0][0] * u + map[0][1] * v + map[0][2];
    let sv = map[1][0] * u + map[1][1] * v + map[1][2];
    (su - su.floor() > 0.5) == (sv - sv.floor() > 0.5)
}

/// `texture::wrap_index` for one integer `i` in f64 (wrap as `texture::WRAP_*`).
pub fn wrap_index_ref(i: i64, n: i64, wrap: u32) -> i64 {
    match wrap {
        crate::texture::WRAP_REPEAT => i.rem_euclid(n),
        crate::texture::WRAP_MIRROR => {
            let r = i.rem_euclid(2 * n);
            if r >= n {
                2 * n - 1 - r
            } else {
                r
            }
        }
        _ => i.clamp(0, n - 1),
    }
}

/// `texture::bitmap_taps` for one point in f64: (x0, x1, y0, y1, wx, wy); columns wrap
/// with `wrap[0]`, rows with `wrap[1]`.
pub fn bitmap_taps_ref(
    u: f64,
    v: f64,
    w: i64,
    h: i64,
    wrap: [u32; 2],
    nearest: bool,
) -> ([i64; 2], [i64; 2], f64, f64) {
    let axis = |t: f64, n: i64, wrap: u32| {
        let pos = if nearest {
            t * n as f64
        } else {
            t * n as f64 - 0.5
        };
        let f = pos.floor();
        let i = f as i64;
        if nearest {
            let k = wrap_index_ref(i, n, wrap);
            ([k, k], 0.0)
        } else {
            (
                [wrap_index_ref(i, n, wrap), wrap_index_ref(i + 1, n, wrap)],
                pos - f,
            )
        }
    };
    let (x, wx) = axis(u, w, wrap[0]);
    let (y, wy) = axis(v, h, wrap[1]);
    (x, y, wx, wy)
}

/// `texture::box_taps` in f64, by a different route: the integral of the input's indicator
/// of texel j over [i·n/m, (i + 1)·n/m), from the cumulative coverage C(x) = clamp(x − j,
/// 0, 1) evaluated at both ends, divided by the width n/m. Returns the weight of every
/// input texel (length n).
pub fn box_weights_ref(n: usize, i: usize) -> Vec<f64> {
    let m = (n / 2).max(1) as f64;
    let w = n as f64 / m;
    let (s, e) = (i as f64 * w, (i as f64 + 1.0) * w);
    (0..n)
        .map(|j| {
            let c = |x: f64| (x - j as f64).clamp(0.0, 1.0);
            (c(e) - c(s)) / w
        })
        .collect()
}

/// `texture::mip_select` for one λ in f64: (l0, l1, t).
pub fn mip_select_ref(lambda: f64, levels: u32) -> (u32, u32, f64) {
    let top = (levels - 1) as f64;
    let l = if lambda.is_nan() {
        0.0
    } else {
        lambda.clamp(0.0, top)
    };
    let f = l.floor();
    (f as u32, (f + 1.0).min(top) as u32, l - f)
}

/// `texture::cone_lambda` in f64.
pub fn cone_lambda_ref(delta: f64, w: f64, cos: f64) -> f64 {
    delta + (w.abs() / cos.abs()).log2()
}
