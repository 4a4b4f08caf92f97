//! Log-log plots of error against time, drawn into an `image::RgbImage` and saved as PNG.
//!
//! A deliberately small rasteriser: axes with decade ticks (labelled) and 2..9 minor ticks,
//! grid lines, one colour and marker shape per series with lines between its points in order
//! of time, a legend, and text in a built-in 5×7 bitmap font (upper case, digits and a little
//! punctuation; lower case is drawn as upper case). It needs no system fonts and no plotting
//! crate: `plotters` would need a font (its `ttf` feature loads system fonts through
//! font-kit, unavailable on a bare CI machine), for a dozen lines of text.

use crate::{Error, Result};
use image::{Rgb, RgbImage};
use std::path::Path;

/// A plot of several panels side by side sharing one legend.
#[derive(Clone, Debug, Default)]
pub struct Chart {
    /// One label per series; series `i` has the same colour and marker in every panel.
    pub series: Vec<String>,
    pub panels: Vec<Panel>,
}

/// One log-log panel.
#[derive(Clone, Debug, Default)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    /// `points[i]`: the (x, y) points of series `i`. Points with a non-positive or non-finite
    /// coordinate cannot be shown on a log axis and are left out.
    pub points: Vec<Vec<(f64, f64)>>,
}

/// Series colours (a colour-blind-friendly order of the usual categorical palette).
pub const PALETTE: [[u8; 3]; 8] = [
    [31, 119, 180],
    [214, 39, 40],
    [44, 160, 44],
    [255, 127, 14],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [23, 190, 207],
];

/// Pixel size of one font cell (the 5×7 glyphs are drawn at 2× scale).
const SCALE: i64 = 2;
const ADVANCE: i64 = 6 * SCALE;
const PANEL_W: i64 = 560;
const PANEL_H: i64 = 420;
const MARGIN_L: i64 = 84;
const MARGIN_R: i64 = 36;
const MARGIN_T: i64 = 40;
const MARGIN_B: i64 = 56;
const LEGEND_ROW: i64 = 24;

const WHITE: Rgb<u8> = Rgb([255, 255, 255]);
const BLACK: Rgb<u8> = Rgb([0, 0, 0]);
const GRID_MAJOR: Rgb<u8> = Rgb([210, 210, 210]);
const GRID_MINOR: Rgb<u8> = Rgb([238, 238, 238]);

/// Draw `chart` into an image.
pub fn draw(chart: &Chart) -> RgbImage {
    let panels = chart.panels.len().max(1) as i64;
    let width = PANEL_W * panels;
    let (legend_rows, layout) = legend_layout(&chart.series, width);
    let height = PANEL_H + 8 + legend_rows * LEGEND_ROW + 8;
    let mut img = RgbImage::from_pixel(width as u32, height as u32, WHITE);
    for (k, p) in chart.panels.iter().enumerate() {
        draw_panel(&mut img, PANEL_W * k as i64, p);
    }
    for (i, (x, y)) in layout.iter().enumerate() {
        let c = Rgb(PALETTE[i % PALETTE.len()]);
        let (x, y) = (*x, PANEL_H + 8 + y);
        line(&mut img, x, y + 7, x + 28, y + 7, c);
        marker(&mut img, x + 14, y + 7, i, c);
        text(&mut img, x + 36, y, &chart.series[i], BLACK);
    }
    img
}

/// Draw `chart` and write it as PNG.
pub fn write_png(path: &Path, chart: &Chart) -> Result<()> {
    let img = draw(chart);
    let mut c = std::io::Cursor::new(Vec::new());
    img.write_to(&mut c, image::ImageFormat::Png)
        .map_err(|e| Error::new(format!("{}: cannot encode plot: {e}", path.display())))?;
    crate::io::output::write_atomic(path, "plot", c.get_ref())
}

/// Legend entries flow left to right, wrapping at the image width: (rows, top-left of each).
fn legend_layout(labels: &[String], width: i64) -> (i64, Vec<(i64, i64)>) {
    let (mut x, mut y, mut out) = (MARGIN_L, 0, Vec::new());
    for l in labels {
        let w = 36 + text_width(l) + 24;
        if x + w > width && x > MARGIN_L {
            x = MARGIN_L;
            y += LEGEND_ROW;
        }
        out.push((x, y));
        x += w;
    }
    let rows = if labels.is_empty() {
        0
    } else {
        y / LEGEND_ROW + 1
    };
    (rows, out)
}

/// A decade range [lo, hi] (log10, integers, lo < hi) covering every value with a little room.
fn decades(values: impl Iterator<Item = f64>) -> (i32, i32) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values {
        let l = v.log10();
        lo = lo.min(l);
        hi = hi.max(l);
    }
    if !lo.is_finite() {
        return (0, 1);
    }
    // The small margin keeps points off the frame.
    let (a, b) = ((lo - 0.1).floor() as i32, (hi + 0.1).ceil() as i32);
    (a, b.max(a + 1))
}

/// A decade's label: plain decimals from 0.001 to 10000, else `1E-5`.
fn decade_label(d: i32) -> String {
    match d {
        -3..=-1 => format!("{:.*}", (-d) as usize, 10f64.powi(d)),
        0..=4 => format!("{}", 10i64.pow(d as u32)),
        _ => format!("1E{d}"),
    }
}

fn usable(p: &(f64, f64)) -> bool {
    p.0.is_finite() && p.1.is_finite() && p.0 > 0.0 && p.1 > 0.0
}

fn draw_panel(img: &mut RgbImage, left: i64, p: &Panel) {
    let (x0, x1) = (left + MARGIN_L, left + PANEL_W - MARGIN_R);
    let (y0, y1) = (MARGIN_T, PANEL_H - MARGIN_B);
    let pts = || p.points.iter().flatten().filter(|q| usable(q));
    let (xa, xb) = decades(pts().map(|q| q.0));
    let (ya, yb) = decades(pts().map(|q| q.1));
    let map_x =
        |v: f64| x0 + ((v.log10() - xa as f64) / (xb - xa) as f64 * (x1 - x0) as f64) as i64;
    let map_y =
        |v: f64| y1 - ((v.log10() - ya as f64) / (yb - ya) as f64 * (y1 - y0) as f64) as i64;
    // Grid and ticks first, so data draws over them.
    for d in xa..=xb {
        for k in 1..10 {
            let v = k as f64 * 10f64.powi(d);
            let x = map_x(v);
            if x > x1 {
                break;
            }
            let major = k == 1;
            line(
                img,
                x,
                y0,
                x,
                y1,
                if major { GRID_MAJOR } else { GRID_MINOR },
            );
            line(img, x, y1, x, y1 - if major { 8 } else { 4 }, BLACK);
            if major {
                let l = decade_label(d);
                text(img, x - text_width(&l) / 2, y1 + 12, &l, BLACK);
            }
        }
    }
    for d in ya..=yb {
        for k in 1..10 {
            let v = k as f64 * 10f64.powi(d);
            let y = map_y(v);
            if y < y0 {
                break;
            }
            let major = k == 1;
            line(
                img,
                x0,
                y,
                x1,
                y,
                if major { GRID_MAJOR } else { GRID_MINOR },
            );
            line(img, x0, y, x0 + if major { 8 } else { 4 }, y, BLACK);
            if major {
                let l = decade_label(d);
                text(img, x0 - 8 - text_width(&l), y - 7, &l, BLACK);
            }
        }
    }
    for (a, b, c, d) in [
        (x0, y0, x1, y0),
        (x0, y1, x1, y1),
        (x0, y0, x0, y1),
        (x1, y0, x1, y1),
    ] {
        line(img, a, b, c, d, BLACK);
    }
    text(
        img,
        left + (PANEL_W - text_width(&p.title)) / 2,
        12,
        &p.title,
        BLACK,
    );
    text(
        img,
        x0 + (x1 - x0 - text_width(&p.x_label)) / 2,
        y1 + 34,
        &p.x_label,
        BLACK,
    );
    if pts().next().is_none() {
        let msg = "NO DATA";
        text(
            img,
            (x0 + x1 - text_width(msg)) / 2,
            (y0 + y1) / 2,
            msg,
            BLACK,
        );
    }
    for (i, series) in p.points.iter().enumerate() {
        let c = Rgb(PALETTE[i % PALETTE.len()]);
        let mut s: Vec<(i64, i64, f64)> = series
            .iter()
            .filter(|q| usable(q))
            .map(|q| (map_x(q.0), map_y(q.1), q.0))
            .collect();
        s.sort_by(|a, b| a.2.total_cmp(&b.2));
        for w in s.windows(2) {
            thick_line(img, w[0].0, w[0].1, w[1].0, w[1].1, c);
        }
        for q in &s {
            marker(img, q.0, q.1, i, c);
        }
    }
}

fn put(img: &mut RgbImage, x: i64, y: i64, c: Rgb<u8>) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, c);
    }
}

/// Bresenham's line, 1 px.
fn line(img: &mut RgbImage, mut x0: i64, mut y0: i64, x1: i64, y1: i64, c: Rgb<u8>) {
    let (dx, dy) = ((x1 - x0).abs(), -(y1 - y0).abs());
    let (sx, sy) = (if x0 < x1 { 1 } else { -1 }, if y0 < y1 { 1 } else { -1 });
    let mut err = dx + dy;
    loop {
        put(img, x0, y0, c);
        if x0 == x1 && y0 == y1 {
            return;
        }
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x0 += sx;
        }
        if e2 <= dx {
            err += dx;
            y0 += sy;
        }
    }
}

/// A 2 px line: the 1 px line drawn at four offsets of a 2×2 pen.
fn thick_line(img: &mut RgbImage, x0: i64, y0: i64, x1: i64, y1: i64, c: Rgb<u8>) {
    for (ox, oy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
        line(img, x0 + ox, y0 + oy, x1 + ox, y1 + oy, c);
    }
}

/// Series `i`'s marker at (x, y): circle, square, triangle, diamond, then again.
fn marker(img: &mut RgbImage, x: i64, y: i64, i: usize, c: Rgb<u8>) {
    const R: i64 = 5;
    for dy in -R..=R {
        for dx in -R..=R {
            let inside = match i % 4 {
                0 => dx * dx + dy * dy <= R * R,
                1 => dx.abs() < R && dy.abs() < R,
                2 => dy < R && 2 * dx.abs() <= dy + R,
                _ => dx.abs() + dy.abs() <= R,
            };
            if inside {
                put(img, x + dx, y + dy, c);
            }
        }
    }
}

fn text_width(s: &str) -> i64 {
    (s.chars().count() as i64 * ADVANCE - SCALE).max(0)
}

/// Draw `s` with its top-left corner at (x, y).
fn text(img: &mut RgbImage, x: i64, y: i64, s: &str, c: Rgb<u8>) {
    for (k, ch) in s.chars().enumerate() {
        let rows = glyph(ch);
        let gx = x + k as i64 * ADVANCE;
        for (r, row) in rows.iter().enumerate() {
            for (col, b) in row.bytes().enumerate() {
                if b != b'#' {
                    continue;
                }
                for sy in 0..SCALE {
                    for sx in 0..SCALE {
                        put(
                            img,
                            gx + col as i64 * SCALE + sx,
                            y + r as i64 * SCALE + sy,
                            c,
                        );
                    }
                }
            }
        }
    }
}

/// The 5×7 glyph of `ch` (lower case as upper case; unknown characters as '?').
fn glyph(ch: char) -> [&'static str; 7] {
    let up = ch.to_ascii_uppercase();
    FONT.iter()
        .find(|(c, _)| *c == up)
        .or_else(|| FONT.iter().find(|(c, _)| *c == '?'))
        .map(|(_, g)| *g)
        .expect("the font has '?'")
}

/// The bitmap font: 7 rows of 5 columns, '#' = ink.
#[rustfmt::skip]
pub(crate) const FONT: &[(char, [&str; 7])] = &[
    ('0', [" ### ", "#   #", "#  ##", "# # #", "##  #", "#   #", " ### "]),
    ('1', ["  #  ", " ##  ", "  #  ", "  #  ", "  #  ", "  #  ", " ### "]),
    ('2', [" ### ", "#   #", "    #", "   # ", "  #  ", " #   ", "#####"]),
    ('3', ["#####", "   # ", "  #  ", "   # ", "    #", "#   #", " ### "]),
    ('4', ["   # ", "  ## ", " # # ", "#  # ", "#####", "   # ", "   # "]),
    ('5', ["#####", "#    ", "#### ", "    #", "    #", "#   #", " ### "]),
    ('6', ["  ## ", " #   ", "#    ", "#### ", "#   #", "#   #", " ### "]),
    ('7', ["#####", "    #", "   # ", "  #  ", " #   ", " #   ", " #   "]),
    ('8', [" ### ", "#   #", "#   #", " ### ", "#   #", "#   #", " ### "]),
    ('9', [" ### ", "#   #", "#   #", " ####", "    #", "   # ", " ##  "]),
    ('A', [" ### ", "#   #", "#   #", "#####", "#   #", "#   #", "#   #"]),
    ('B', ["#### ", "#   #", "#   #", "#### ", "#   #", "#   #", "#### "]),
    ('C', [" ### ", "#   #", "#    ", "#    ", "#    ", "#   #", " ### "]),
    ('D', ["#### ", "#   #", "#   #", "#   #", "#   #", "#   #", "#### "]),
    ('E', ["#####", "#    ", "#    ", "#### ", "#    ", "#    ", "#####"]),
    ('F', ["#####", "#    ", "#    ", "#### ", "#    ", "#    ", "#    "]),
    ('G', [" ### ", "#   #", "#    ", "# ###", "#   #", "#   #", " ####"]),
    ('H', ["#   #", "#   #", "#   #", "#####", "#   #", "#   #", "#   #"]),
    ('I', [" ### ", "  #  ", "  #  ", "  #  ", "  #  ", "  #  ", " ### "]),
    ('J', ["  ###", "   # ", "   # ", "   # ", "   # ", "#  # ", " ##  "]),
    ('K', ["#   #", "#  # ", "# #  ", "##   ", "# #  ", "#  # ", "#   #"]),
    ('L', ["#    ", "#    ", "#    ", "#    ", "#    ", "#    ", "#####"]),
    ('M', ["#   #", "## ##", "# # #", "# # #", "#   #", "#   #", "#   #"]),
    ('N', ["#   #", "#   #", "##  #", "# # #", "#  ##", "#   #", "#   #"]),
    ('O', [" ### ", "#   #", "#   #", "#   #", "#   #", "#   #", " ### "]),
    ('P', ["#### ", "#   #", "#   #", "#### ", "#    ", "#    ", "#    "]),
    ('Q', [" ### ", "#   #", "#   #", "#   #", "# # #", "#  # ", " ## #"]),
    ('R', ["#### ", "#   #", "#   #", "#### ", "# #  ", "#  # ", "#   #"]),
    ('S', [" ####", "#    ", "#    ", " ### ", "    #", "    #", "#### "]),
    ('T', ["#####", "  #  ", "  #  ", "  #  ", "  #  ", "  #  ", "  #  "]),
    ('U', ["#   #", "#   #", "#   #", "#   #", "#   #", "#   #", " ### "]),
    ('V', ["#   #", "#   #", "#   #", "#   #", "#   #", " # # ", "  #  "]),
    ('W', ["#   #", "#   #", "#   #", "# # #", "# # #", "# # #", " # # "]),
    ('X', ["#   #", "#   #", " # # ", "  #  ", " # # ", "#   #", "#   #"]),
    ('Y', ["#   #", "#   #", " # # ", "  #  ", "  #  ", "  #  ", "  #  "]),
    ('Z', ["#####", "    #", "   # ", "  #  ", " #   ", "#    ", "#####"]),
    (' ', ["     ", "     ", "     ", "     ", "     ", "     ", "     "]),
    ('.', ["     ", "     ", "     ", "     ", "     ", " ##  ", " ##  "]),
    (',', ["     ", "     ", "     ", "     ", " ##  ", "  #  ", " #   "]),
    ('-', ["     ", "     ", "     ", "#####", "     ", "     ", "     "]),
    ('+', ["     ", "  #  ", "  #  ", "#####", "  #  ", "  #  ", "     "]),
    ('(', ["   # ", "  #  ", " #   ", " #   ", " #   ", "  #  ", "   # "]),
    (')', [" #   ", "  #  ", "   # ", "   # ", "   # ", "  #  ", " #   "]),
    ('[', [" ### ", " #   ", " #   ", " #   ", " #   ", " #   ", " ### "]),
    (']', [" ### ", "   # ", "   # ", "   # ", "   # ", "   # ", " ### "]),
    ('/', ["     ", "    #", "   # ", "  #  ", " #   ", "#    ", "     "]),
    (':', ["     ", " ##  ", " ##  ", "     ", " ##  ", " ##  ", "     "]),
    ('=', ["     ", "     ", "#####", "     ", "#####", "     ", "     "]),
    ('_', ["     ", "     ", "     ", "     ", "     ", "     ", "#####"]),
    ('%', ["##   ", "##  #", "   # ", "  #  ", " #   ", "#  ##", "   ##"]),
    ('*', ["     ", "  #  ", "# # #", " ### ", "# # #", "  #  ", "     "]),
    ('^', ["  #  ", " # # ", "#   #", "     ", "     ", "     ", "     "]),
    ('<', ["   # ", "  #  ", " #   ", "#    ", " #   ", "  #  ", "   # "]),
    ('>', [" #   ", "  #  ", "   # ", "    #", "   # ", "  #  ", " #   "]),
    ('!', ["  #  ", "  #  ", "  #  ", "  #  ", "  #  ", "     ", "  #  "]),
    ('\'', ["  #  ", "  #  ", " #   ", "     ", "     ", "     ", "     "]),
    ('?', [" ### ", "#   #", "    #", "   # ", "  #  ", "     ", "  #  "]),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn font_glyphs_are_5x7_and_unique() {
        for (i, (c, rows)) in FONT.iter().enumerate() {
            for r in rows {
                assert_eq!(r.len(), 5, "glyph {c:?}: row {r:?}");
                assert!(r.bytes().all(|b| b == b'#' || b == b' '), "glyph {c:?}");
            }
            assert!(FONT[i + 1..].iter().all(|(d, _)| d != c), "{c:?} twice");
            assert_eq!(*c == ' ', rows.iter().all(|r| r.trim().is_empty()), "{c:?}");
        }
    }

    #[test]
    fn decades_cover_the_data_and_labels_read_well() {
        assert_eq!(decades([0.5, 20.0].into_iter()), (-1, 2));
        assert_eq!(decades([1.0].into_iter()), (-1, 1));
        assert_eq!(decades([3.0, 4.0].into_iter()), (0, 1));
        // Points within 0.1 decade of a decade line get the next decade as room.
        assert_eq!(decades([0.0109, 0.043].into_iter()), (-3, -1));
        assert_eq!(decades(std::iter::empty()), (0, 1));
        assert_eq!(decade_label(-3), "0.001");
        assert_eq!(decade_label(0), "1");
        assert_eq!(decade_label(3), "1000");
        assert_eq!(decade_label(-5), "1E-5");
    }
}
