//! A small rasteriser for `compare --convergence --plot`: log–log line charts with decade
//! ticks, labels and a legend, drawn into an RGB buffer and encoded as PNG. A 5×7 bitmap
//! font covers the digits, capitals and a few signs; text is drawn in capitals.

/// One curve of a chart.
#[derive(Clone, Debug)]
pub struct Curve {
    /// Legend text.
    pub label: String,
    /// Line and marker colour.
    pub color: [u8; 3],
    /// Drawn dashed (a baseline's curves).
    pub dashed: bool,
    /// The points (x, y, label), joined in order; points with x or y ≤ 0 or not finite
    /// cannot sit on log axes and are left out. Labels are drawn beside non-dashed curves'
    /// markers.
    pub points: Vec<(f64, f64, String)>,
}

/// A log–log chart.
#[derive(Clone, Debug)]
pub struct Chart {
    /// Title of the x axis, under it.
    pub x_title: String,
    /// Title of the y axis, above it.
    pub y_title: String,
    /// The curves, in legend order.
    pub curves: Vec<Curve>,
}

/// The smallest and largest plot sides, in pixels: below 240 × 180 the labels overlap the
/// curves; 8192 is far beyond any screen.
pub const MIN_SIZE: (u32, u32) = (240, 180);
/// See [`MIN_SIZE`].
pub const MAX_SIDE: u32 = 8192;

/// Distinct colours for the curves (the first four of matplotlib's "tab10", which stay
/// apart for the common colour-vision deficiencies better than pure primaries).
pub const PALETTE: [[u8; 3]; 4] = [[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40]];

/// `color` mixed half and half with white: the colour of a baseline's curve.
pub fn lighter(color: [u8; 3]) -> [u8; 3] {
    color.map(|c| ((u16::from(c) + 255) / 2) as u8)
}

/// The chart as a `width` × `height` PNG.
///
/// # Errors
/// A size outside [`MIN_SIZE`] … [`MAX_SIDE`].
pub fn render_png(chart: &Chart, width: u32, height: u32) -> Result<Vec<u8>, String> {
    check_size(width, height)?;
    let canvas = draw(chart, width, height);
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(|e| e.to_string())?;
    writer
        .write_image_data(&canvas.pixels)
        .map_err(|e| e.to_string())?;
    writer.finish().map_err(|e| e.to_string())?;
    Ok(bytes)
}

/// Whether `width` × `height` is a size [`render_png`] draws.
pub fn check_size(width: u32, height: u32) -> Result<(), String> {
    let (w0, h0) = MIN_SIZE;
    if width < w0 || height < h0 || width > MAX_SIDE || height > MAX_SIDE {
        return Err(format!(
            "plot size {width}x{height}: expected {w0}x{h0} to {MAX_SIDE}x{MAX_SIDE} pixels"
        ));
    }
    Ok(())
}

/// An RGB image, row by row from the top.
struct Canvas {
    width: i64,
    height: i64,
    pixels: Vec<u8>,
}

impl Canvas {
    fn new(width: u32, height: u32) -> Self {
        Canvas {
            width: i64::from(width),
            height: i64::from(height),
            pixels: vec![255; width as usize * height as usize * 3],
        }
    }

    fn set(&mut self, x: i64, y: i64, color: [u8; 3]) {
        if (0..self.width).contains(&x) && (0..self.height).contains(&y) {
            let i = ((y * self.width + x) * 3) as usize;
            self.pixels[i..i + 3].copy_from_slice(&color);
        }
    }

    fn rect(&mut self, [x0, y0, x1, y1]: [i64; 4], color: [u8; 3]) {
        for y in y0..=y1 {
            for x in x0..=x1 {
                self.set(x, y, color);
            }
        }
    }

    /// A line `thickness` pixels wide, clipped to `clip` = [x0, y0, x1, y1]; dashed lines
    /// alternate `dash` pixels drawn and `dash` × 2/3 left out.
    fn line(
        &mut self,
        (ax, ay): (f64, f64),
        (bx, by): (f64, f64),
        color: [u8; 3],
        thickness: i64,
        dash: Option<f64>,
        clip: [i64; 4],
    ) {
        let length = (bx - ax).hypot(by - ay);
        // Half-pixel steps leave no gaps in a line of any slope.
        let steps = (length * 2.0).ceil().max(1.0) as usize;
        let r = thickness / 2;
        for i in 0..=steps {
            let f = i as f64 / steps as f64;
            if let Some(dash) = dash
                && (f * length) % (dash * 5.0 / 3.0) > dash
            {
                continue;
            }
            let (x, y) = (
                (ax + f * (bx - ax)).round() as i64,
                (ay + f * (by - ay)).round() as i64,
            );
            for dy in -r..=thickness - 1 - r {
                for dx in -r..=thickness - 1 - r {
                    let (px, py) = (x + dx, y + dy);
                    if (clip[0]..=clip[2]).contains(&px) && (clip[1]..=clip[3]).contains(&py) {
                        self.set(px, py, color);
                    }
                }
            }
        }
    }

    /// `text` in capitals with its top left at (x, y), each font pixel `scale` pixels.
    fn text(&mut self, x: i64, y: i64, text: &str, scale: i64, color: [u8; 3]) {
        for (i, c) in text.chars().enumerate() {
            let left = x + i as i64 * 6 * scale;
            let Some(rows) = glyph(c) else { continue };
            for (row, bits) in rows.iter().enumerate() {
                for column in 0..5 {
                    if bits & (0x10 >> column) != 0 {
                        let (px, py) = (left + column * scale, y + row as i64 * scale);
                        self.rect([px, py, px + scale - 1, py + scale - 1], color);
                    }
                }
            }
        }
    }
}

/// Width in pixels of `text` drawn at `scale`.
fn text_width(text: &str, scale: i64) -> i64 {
    (text.chars().count() as i64 * 6 - 1).max(0) * scale
}

/// The 5×7 glyph of `c` (capitals for letters), rows from the top, bit 4 the leftmost
/// column; `None` for a space or a character the font lacks.
fn glyph(c: char) -> Option<[u8; 7]> {
    let c = c.to_ascii_uppercase();
    FONT.iter().find(|(g, _)| *g == c).map(|(_, rows)| *rows)
}

/// The bitmap font: a classic 5×7 design, drawn for this chart.
const FONT: &[(char, [u8; 7])] = &[
    ('0', [0x0e, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0e]),
    ('1', [0x04, 0x0c, 0x04, 0x04, 0x04, 0x04, 0x0e]),
    ('2', [0x0e, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1f]),
    ('3', [0x1f, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0e]),
    ('4', [0x02, 0x06, 0x0a, 0x12, 0x1f, 0x02, 0x02]),
    ('5', [0x1f, 0x10, 0x1e, 0x01, 0x01, 0x11, 0x0e]),
    ('6', [0x06, 0x08, 0x10, 0x1e, 0x11, 0x11, 0x0e]),
    ('7', [0x1f, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08]),
    ('8', [0x0e, 0x11, 0x11, 0x0e, 0x11, 0x11, 0x0e]),
    ('9', [0x0e, 0x11, 0x11, 0x0f, 0x01, 0x02, 0x0c]),
    ('A', [0x0e, 0x11, 0x11, 0x1f, 0x11, 0x11, 0x11]),
    ('B', [0x1e, 0x11, 0x11, 0x1e, 0x11, 0x11, 0x1e]),
    ('C', [0x0e, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0e]),
    ('D', [0x1c, 0x12, 0x11, 0x11, 0x11, 0x12, 0x1c]),
    ('E', [0x1f, 0x10, 0x10, 0x1e, 0x10, 0x10, 0x1f]),
    ('F', [0x1f, 0x10, 0x10, 0x1e, 0x10, 0x10, 0x10]),
    ('G', [0x0e, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0f]),
    ('H', [0x11, 0x11, 0x11, 0x1f, 0x11, 0x11, 0x11]),
    ('I', [0x0e, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0e]),
    ('J', [0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0c]),
    ('K', [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11]),
    ('L', [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1f]),
    ('M', [0x11, 0x1b, 0x15, 0x15, 0x11, 0x11, 0x11]),
    ('N', [0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11]),
    ('O', [0x0e, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0e]),
    ('P', [0x1e, 0x11, 0x11, 0x1e, 0x10, 0x10, 0x10]),
    ('Q', [0x0e, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0d]),
    ('R', [0x1e, 0x11, 0x11, 0x1e, 0x14, 0x12, 0x11]),
    ('S', [0x0f, 0x10, 0x10, 0x0e, 0x01, 0x01, 0x1e]),
    ('T', [0x1f, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04]),
    ('U', [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0e]),
    ('V', [0x11, 0x11, 0x11, 0x11, 0x11, 0x0a, 0x04]),
    ('W', [0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0a]),
    ('X', [0x11, 0x11, 0x0a, 0x04, 0x0a, 0x11, 0x11]),
    ('Y', [0x11, 0x11, 0x0a, 0x04, 0x04, 0x04, 0x04]),
    ('Z', [0x1f, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1f]),
    ('.', [0x00, 0x00, 0x00, 0x00, 0x00, 0x0c, 0x0c]),
    (',', [0x00, 0x00, 0x00, 0x00, 0x0c, 0x04, 0x08]),
    ('-', [0x00, 0x00, 0x00, 0x1f, 0x00, 0x00, 0x00]),
    ('+', [0x00, 0x04, 0x04, 0x1f, 0x04, 0x04, 0x00]),
    ('(', [0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02]),
    (')', [0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08]),
    ('/', [0x00, 0x01, 0x02, 0x04, 0x08, 0x10, 0x00]),
    ('=', [0x00, 0x00, 0x1f, 0x00, 0x1f, 0x00, 0x00]),
    ('x', [0x00, 0x00, 0x11, 0x0a, 0x04, 0x0a, 0x11]),
    (':', [0x00, 0x0c, 0x0c, 0x00, 0x0c, 0x0c, 0x00]),
    ('%', [0x18, 0x19, 0x02, 0x04, 0x08, 0x13, 0x03]),
];

const BLACK: [u8; 3] = [0, 0, 0];
const GRID: [u8; 3] = [225, 225, 225];
const AXIS: [u8; 3] = [90, 90, 90];

/// Decades spanned by the positive finite values of `values`, as [lo, hi] exponents of 10
/// (at least one decade; [0, 1] when there is no such value).
fn decades(values: impl Iterator<Item = f64>) -> (i32, i32) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite() && *v > 0.0) {
        lo = lo.min(v.log10());
        hi = hi.max(v.log10());
    }
    if lo > hi {
        return (0, 1);
    }
    let (lo, hi) = (lo.floor() as i32, hi.ceil() as i32);
    (lo, hi.max(lo + 1))
}

/// Whether a point can sit on log axes.
fn plottable(x: f64, y: f64) -> bool {
    x.is_finite() && y.is_finite() && x > 0.0 && y > 0.0
}

fn draw(chart: &Chart, width: u32, height: u32) -> Canvas {
    let mut canvas = Canvas::new(width, height);
    // Labels at twice the font size once the chart is large enough to hold them.
    let s: i64 = if width >= 480 && height >= 360 { 2 } else { 1 };
    let glyph_h = 7 * s;
    let points = || {
        chart
            .curves
            .iter()
            .flat_map(|c| c.points.iter())
            .filter(|p| plottable(p.0, p.1))
    };
    let (x_lo, x_hi) = decades(points().map(|p| p.0));
    let (y_lo, y_hi) = decades(points().map(|p| p.1));

    // The plot area: room for the y labels ("10" and an exponent) on the left, the x labels
    // and title below, the y title above.
    let left = text_width("10-00", s) + 12 * s;
    let top = glyph_h + 12 * s;
    // Room on the right for half of the last decade's label, centred under its tick.
    let last_label = text_width("10", s) + text_width(&x_hi.to_string(), 1.max(s - 1)) + s;
    let right = i64::from(width) - (10 * s).max(last_label / 2 + 4 * s);
    let bottom = i64::from(height) - 2 * glyph_h - 18 * s;
    let area = [left, top, right, bottom];
    let px = |x: f64| {
        left as f64 + (x.log10() - f64::from(x_lo)) / f64::from(x_hi - x_lo) * (right - left) as f64
    };
    let py = |y: f64| {
        bottom as f64
            - (y.log10() - f64::from(y_lo)) / f64::from(y_hi - y_lo) * (bottom - top) as f64
    };

    // Grid at every decade, minor ticks at 2…9 times it, labels 10^k.
    let tick = 6 * s;
    for k in x_lo..=x_hi {
        let x = px(10f64.powi(k)).round() as i64;
        canvas.rect([x, top, x, bottom], GRID);
        canvas.rect([x, bottom - tick, x, bottom], AXIS);
        let label_w = text_width("10", s) + text_width(&k.to_string(), 1.max(s - 1));
        power_label(&mut canvas, x - label_w / 2, bottom + 6 * s, k, s);
        if k < x_hi {
            for m in 2..10 {
                let x = px(f64::from(m) * 10f64.powi(k)).round() as i64;
                canvas.rect([x, bottom - tick / 2, x, bottom], AXIS);
            }
        }
    }
    for k in y_lo..=y_hi {
        let y = py(10f64.powi(k)).round() as i64;
        canvas.rect([left, y, right, y], GRID);
        canvas.rect([left, y, left + tick, y], AXIS);
        let label_w = text_width("10", s) + text_width(&k.to_string(), 1.max(s - 1));
        power_label(&mut canvas, left - 6 * s - label_w, y - glyph_h / 2, k, s);
        if k < y_hi {
            for m in 2..10 {
                let y = py(f64::from(m) * 10f64.powi(k)).round() as i64;
                canvas.rect([left, y, left + tick / 2, y], AXIS);
            }
        }
    }
    // The frame.
    canvas.rect([left, top, right, top], AXIS);
    canvas.rect([left, bottom, right, bottom], AXIS);
    canvas.rect([left, top, left, bottom], AXIS);
    canvas.rect([right, top, right, bottom], AXIS);
    // Titles: x centred under its labels, y above its axis.
    let x_title_w = text_width(&chart.x_title, s);
    canvas.text(
        (left + right - x_title_w) / 2,
        bottom + glyph_h + 12 * s,
        &chart.x_title,
        s,
        BLACK,
    );
    canvas.text(4 * s, 4 * s, &chart.y_title, s, BLACK);

    // Curves: lines, then markers and their labels on top.
    for curve in &chart.curves {
        let pts: Vec<(f64, f64, &str)> = curve
            .points
            .iter()
            .filter(|p| plottable(p.0, p.1))
            .map(|p| (px(p.0), py(p.1), p.2.as_str()))
            .collect();
        let dash = curve.dashed.then_some(9.0 * s as f64);
        for w in pts.windows(2) {
            canvas.line(
                (w[0].0, w[0].1),
                (w[1].0, w[1].1),
                curve.color,
                s + 1,
                dash,
                area,
            );
        }
        for &(x, y, label) in &pts {
            let (x, y) = (x.round() as i64, y.round() as i64);
            let r = if curve.dashed { s } else { s + 1 };
            canvas.rect([x - r, y - r, x + r, y + r], curve.color);
            if !curve.dashed && !label.is_empty() {
                canvas.text(x + 3 * s, y - 3 * s - 7, label, 1, curve.color);
            }
        }
    }

    // Legend, top right inside the plot area.
    let sample = 24 * s;
    let longest = chart
        .curves
        .iter()
        .map(|c| text_width(&c.label, s))
        .max()
        .unwrap_or(0);
    let line_h = glyph_h + 6 * s;
    let box_w = sample + longest + 16 * s;
    let box_h = chart.curves.len() as i64 * line_h + 6 * s;
    // In the corner of the plot area the curves cross least (convergence curves run from
    // top left to bottom right, so usually top right).
    let corners = [
        (right - box_w - 6 * s, top + 6 * s),
        (left + 6 * s, bottom - box_h - 6 * s),
        (left + 6 * s, top + 6 * s),
        (right - box_w - 6 * s, bottom - box_h - 6 * s),
    ];
    let covered = |(bx, by): (i64, i64)| {
        let inside = |(x, y): (f64, f64)| {
            (bx as f64..=(bx + box_w) as f64).contains(&x)
                && (by as f64..=(by + box_h) as f64).contains(&y)
        };
        let mut n = 0;
        for curve in &chart.curves {
            let pts: Vec<(f64, f64)> = curve
                .points
                .iter()
                .filter(|p| plottable(p.0, p.1))
                .map(|p| (px(p.0), py(p.1)))
                .collect();
            for w in pts.windows(2) {
                n += (0..=32)
                    .map(|i| f64::from(i) / 32.0)
                    .filter(|f| {
                        inside((
                            w[0].0 + f * (w[1].0 - w[0].0),
                            w[0].1 + f * (w[1].1 - w[0].1),
                        ))
                    })
                    .count();
            }
            n += pts.iter().filter(|p| inside(**p)).count();
        }
        n
    };
    let (bx, by) = corners
        .into_iter()
        .min_by_key(|c| covered(*c))
        .unwrap_or(corners[0]);
    if !chart.curves.is_empty() {
        canvas.rect([bx, by, bx + box_w, by + box_h], [255, 255, 255]);
        canvas.rect([bx, by, bx + box_w, by], AXIS);
        canvas.rect([bx, by + box_h, bx + box_w, by + box_h], AXIS);
        canvas.rect([bx, by, bx, by + box_h], AXIS);
        canvas.rect([bx + box_w, by, bx + box_w, by + box_h], AXIS);
    }
    for (i, curve) in chart.curves.iter().enumerate() {
        let y = by + 6 * s + i as i64 * line_h;
        let mid = (y + glyph_h / 2) as f64;
        let dash = curve.dashed.then_some(6.0 * s as f64);
        let x0 = (bx + 6 * s) as f64;
        let whole = [0, 0, i64::from(width) - 1, i64::from(height) - 1];
        canvas.line(
            (x0, mid),
            (x0 + sample as f64, mid),
            curve.color,
            s + 1,
            dash,
            whole,
        );
        canvas.text(bx + 10 * s + sample, y, &curve.label, s, BLACK);
    }
    canvas
}

/// "10" with the exponent `k` raised after it, its top left at (x, y).
fn power_label(canvas: &mut Canvas, x: i64, y: i64, k: i32, s: i64) {
    canvas.text(x, y, "10", s, BLACK);
    let small = 1.max(s - 1);
    canvas.text(
        x + text_width("10", s) + s,
        y - 3 * s,
        &k.to_string(),
        small,
        BLACK,
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chart() -> Chart {
        Chart {
            x_title: "seconds".into(),
            y_title: "relMSE".into(),
            curves: vec![
                Curve {
                    label: "a".into(),
                    color: PALETTE[0],
                    dashed: false,
                    points: vec![(0.01, 1.0, "1".into()), (0.1, 0.1, "16".into())],
                },
                Curve {
                    label: "a (baseline)".into(),
                    color: lighter(PALETTE[0]),
                    dashed: true,
                    points: vec![(0.02, 1.0, String::new()), (0.2, 0.1, String::new())],
                },
            ],
        }
    }

    /// Every glyph is 5 columns wide, and the font has what the charts write.
    #[test]
    fn font_covers_the_labels() {
        for (c, rows) in FONT {
            assert!(rows.iter().all(|r| *r < 32), "{c}");
        }
        for c in "0123456789-RELMSE SECONDS(BASELINE)SUBDIVISION TESSELLATION CLIPPING".chars() {
            assert!(c == ' ' || glyph(c).is_some(), "{c}");
        }
    }

    #[test]
    fn decades_round_outwards() {
        assert_eq!(decades([0.03, 2.0].into_iter()), (-2, 1));
        assert_eq!(decades([1.0].into_iter()), (0, 1));
        assert_eq!(decades([0.0, f64::NAN].into_iter()), (0, 1));
    }

    /// The chart has the curves' colours, the baseline's lighter one and black text.
    #[test]
    fn draws_curves_and_text() {
        let canvas = draw(&chart(), 400, 300);
        let has = |c: [u8; 3]| canvas.pixels.chunks(3).any(|p| p == c);
        assert!(has(PALETTE[0]) && has(lighter(PALETTE[0])) && has(BLACK));
        assert!(check_size(100, 100).is_err());
        assert!(render_png(&chart(), 240, 180).is_ok());
    }
}
