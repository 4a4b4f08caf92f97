//! Scalar twin of `texture`, in f64.

/// `texture::checkerboard` for one point: `map` rows applied to (u, v, 1), then the same
/// square rule. Returns true for colour 0.
pub fn checkerboard_ref(u: f64, v: f64, map: [[f64; 3]; 2]) -> bool {
    let su = map[0][0] * u + map[0][1] * v + map[0][2];
    let sv = map[1][0] * u + map[1][1] * v + map[1][2];
    (su - su.floor() > 0.5) == (sv - sv.floor() > 0.5)
}
