//! A small line-chart writer for SVG. Hand-written on purpose: a chart of three time series needs
//! axes, ticks, polylines and a legend, and an SVG is text; a plotting crate would add font
//! handling and a dependency tree for no gain here.

use std::fmt::Write;

/// One line on the chart.
pub struct Series<'a> {
    pub label: &'a str,
    pub color: &'a str,
    pub dashed: bool,
    pub points: Vec<(f64, f64)>,
}

pub struct Chart<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub series: Vec<Series<'a>>,
    /// Optional logarithmic axes (for percentile plots), base 10.
    pub log_x: bool,
    pub log_y: bool,
    /// Draw earlier series wider, so that a curve another one follows closely still shows (Fig. 8).
    pub widen_earlier: bool,
    /// Vertical markers: (x, label).
    pub markers: Vec<(f64, String)>,
}

const W: f64 = 960.0;
const H: f64 = 480.0;
const L: f64 = 80.0;
const R: f64 = 20.0;
const T: f64 = 40.0;
const B: f64 = 60.0;

/// Keeps at most about `bins` x 2 points: the minimum and maximum of each bin, so peaks survive.
pub fn decimate(points: &[(f64, f64)], bins: usize) -> Vec<(f64, f64)> {
    if points.len() <= 2 * bins || bins == 0 {
        return points.to_vec();
    }
    let per = points.len().div_ceil(bins);
    let mut out = Vec::with_capacity(2 * bins + 2);
    for chunk in points.chunks(per) {
        let (mut lo, mut hi) = (chunk[0], chunk[0]);
        for &p in chunk {
            if p.1 < lo.1 {
                lo = p;
            }
            if p.1 > hi.1 {
                hi = p;
            }
        }
        if lo.0 <= hi.0 {
            out.extend([lo, hi]);
        } else {
            out.extend([hi, lo]);
        }
    }
    out
}

/// "Nice" tick step for a span: 1, 2 or 5 times a power of ten.
fn tick_step(span: f64, target: f64) -> f64 {
    let raw = span / target;
    let p = 10f64.powf(raw.log10().floor());
    let m = raw / p;
    p * if m < 1.5 {
        1.0
    } else if m < 3.5 {
        2.0
    } else if m < 7.5 {
        5.0
    } else {
        10.0
    }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The plotted ranges (in axis units: log10 of the value on a log axis) and the mapping to pixels.
struct Frame {
    log_x: bool,
    log_y: bool,
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

impl Frame {
    /// The ranges of every finite point, y padded by 5 %; a unit range when there is nothing.
    fn of(c: &Chart) -> Self {
        let mut f = Frame {
            log_x: c.log_x,
            log_y: c.log_y,
            x0: f64::MAX,
            x1: f64::MIN,
            y0: f64::MAX,
            y1: f64::MIN,
        };
        let pts = c.series.iter().flat_map(|s| s.points.iter()).filter(finite);
        for &(x, y) in pts {
            let (x, y) = (f.ax(x), f.ay(y));
            (f.x0, f.x1) = (f.x0.min(x), f.x1.max(x));
            (f.y0, f.y1) = (f.y0.min(y), f.y1.max(y));
        }
        if f.x0 > f.x1 {
            (f.x0, f.x1, f.y0, f.y1) = (0.0, 1.0, 0.0, 1.0);
        }
        if f.x1 == f.x0 {
            f.x1 = f.x0 + 1.0;
        }
        let pad = 0.05 * (f.y1 - f.y0).max(1e-12);
        (f.y0, f.y1) = (f.y0 - pad, f.y1 + pad);
        f
    }

    fn ax(&self, x: f64) -> f64 {
        if self.log_x { x.max(1e-300).log10() } else { x }
    }

    fn ay(&self, y: f64) -> f64 {
        if self.log_y { y.max(1e-300).log10() } else { y }
    }

    /// Pixel column of an axis value, and of a data value.
    fn px_axis(&self, v: f64) -> f64 {
        L + (v - self.x0) / (self.x1 - self.x0) * (W - L - R)
    }

    fn px(&self, x: f64) -> f64 {
        self.px_axis(self.ax(x))
    }

    /// Pixel row of an axis value, and of a data value.
    fn py_axis(&self, v: f64) -> f64 {
        T + (self.y1 - v) / (self.y1 - self.y0) * (H - T - B)
    }

    fn py(&self, y: f64) -> f64 {
        self.py_axis(self.ay(y))
    }
}

fn finite(p: &&(f64, f64)) -> bool {
    p.0.is_finite() && p.1.is_finite()
}

fn dash(ser: &Series) -> &'static str {
    if ser.dashed {
        r#" stroke-dasharray="6,4""#
    } else {
        ""
    }
}

impl Chart<'_> {
    pub fn render(&self) -> String {
        let f = Frame::of(self);
        let mut s = String::new();
        let _ = write!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" font-family="sans-serif" font-size="12">
<rect width="100%" height="100%" fill="white"/>
<text x="{}" y="24" text-anchor="middle" font-size="15">{}</text>
"#,
            W / 2.0,
            esc(self.title)
        );
        grid_y(&mut s, &f);
        grid_x(&mut s, &f);
        self.frame_and_labels(&mut s);
        self.markers(&mut s, &f);
        self.polylines(&mut s, &f);
        self.legend(&mut s);
        s.push_str("</svg>\n");
        s
    }

    fn frame_and_labels(&self, s: &mut String) {
        let _ = writeln!(
            s,
            r##"<rect x="{L}" y="{T}" width="{}" height="{}" fill="none" stroke="#333"/>
<text x="{}" y="{}" text-anchor="middle">{}</text>
<text transform="translate(18,{}) rotate(-90)" text-anchor="middle">{}</text>"##,
            W - L - R,
            H - T - B,
            (L + W - R) / 2.0,
            H - 16.0,
            esc(self.x_label),
            (T + H - B) / 2.0,
            esc(self.y_label)
        );
    }

    fn markers(&self, s: &mut String, f: &Frame) {
        for (x, label) in &self.markers {
            let px = f.px(*x);
            let _ = writeln!(
                s,
                r##"<line x1="{px:.1}" y1="{T}" x2="{px:.1}" y2="{}" stroke="#888" stroke-dasharray="2,3"/><text x="{:.1}" y="{}" font-size="10">{}</text>"##,
                H - B,
                px + 3.0,
                H - B - 6.0,
                esc(label)
            );
        }
    }

    fn polylines(&self, s: &mut String, f: &Frame) {
        for (i, ser) in self.series.iter().enumerate() {
            let mut d = String::with_capacity(ser.points.len() * 16);
            for &(x, y) in ser.points.iter().filter(finite) {
                let _ = write!(d, "{:.1},{:.1} ", f.px(x), f.py(y));
            }
            // Earlier series are drawn wider, so a curve that another one follows closely still shows.
            let width = if self.widen_earlier {
                1.4 + 1.2 * (self.series.len() - 1 - i) as f64
            } else {
                1.6
            };
            let _ = writeln!(
                s,
                r#"<polyline fill="none" stroke="{}" stroke-width="{width:.1}"{} points="{}"/>"#,
                ser.color,
                dash(ser),
                d.trim_end()
            );
        }
    }

    /// Top right, on a white box.
    fn legend(&self, s: &mut String) {
        let longest = self.series.iter().map(|s| s.label.chars().count()).max();
        let lw = 12.0 + 7.0 * longest.unwrap_or(0) as f64 + 40.0;
        let lx = W - R - lw - 8.0;
        let _ = writeln!(
            s,
            r##"<rect x="{lx:.1}" y="{}" width="{lw:.1}" height="{}" fill="white" fill-opacity="0.9" stroke="#999"/>"##,
            T + 6.0,
            8.0 + 16.0 * self.series.len() as f64
        );
        for (i, ser) in self.series.iter().enumerate() {
            let ly = T + 20.0 + 16.0 * i as f64;
            let _ = writeln!(
                s,
                r#"<line x1="{:.1}" y1="{ly}" x2="{:.1}" y2="{ly}" stroke="{}" stroke-width="2"{}/><text x="{:.1}" y="{}">{}</text>"#,
                lx + 8.0,
                lx + 32.0,
                ser.color,
                dash(ser),
                lx + 38.0,
                ly + 4.0,
                esc(ser.label)
            );
        }
    }
}

/// Horizontal grid lines with their labels: each decade on a log axis, else a nice step.
fn grid_y(s: &mut String, f: &Frame) {
    let mut line = |v: f64, label: String| {
        let py = f.py_axis(v);
        let _ = writeln!(
            s,
            r##"<line x1="{L}" y1="{py:.1}" x2="{}" y2="{py:.1}" stroke="#ddd"/><text x="{}" y="{:.1}" text-anchor="end">{}</text>"##,
            W - R,
            L - 6.0,
            py + 4.0,
            label
        );
    };
    if f.log_y {
        let mut d = f.y0.ceil();
        while d <= f.y1 {
            let v = 10f64.powf(d);
            line(d, fmt_tick(v, v));
            d += 1.0;
        }
    } else {
        let ys = tick_step(f.y1 - f.y0, 6.0);
        let mut y = (f.y0 / ys).ceil() * ys;
        while y <= f.y1 {
            line(y, fmt_tick(y, ys));
            y += ys;
        }
    }
}

/// Vertical grid lines with their labels: each decade on a log axis, else a nice step.
fn grid_x(s: &mut String, f: &Frame) {
    let mut line = |px: f64, label: String| {
        let _ = writeln!(
            s,
            r##"<line x1="{px:.1}" y1="{T}" x2="{px:.1}" y2="{}" stroke="#ddd"/><text x="{px:.1}" y="{}" text-anchor="middle">{}</text>"##,
            H - B,
            H - B + 18.0,
            label
        );
    };
    if f.log_x {
        let mut d = f.x0.floor();
        while d <= f.x1 {
            let px = f.px_axis(d);
            if px >= L - 0.5 {
                let v = 10f64.powf(d);
                line(px, fmt_tick(v, v));
            }
            d += 1.0;
        }
    } else {
        let xs = tick_step(f.x1 - f.x0, 10.0);
        let mut x = (f.x0 / xs).ceil() * xs;
        while x <= f.x1 {
            line(f.px(x), fmt_tick(x, xs));
            x += xs;
        }
    }
}

fn fmt_tick(v: f64, step: f64) -> String {
    let v = if v.abs() < step * 1e-9 { 0.0 } else { v };
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    format!("{v:.decimals$}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_extremes() {
        let pts: Vec<(f64, f64)> = (0..10_000)
            .map(|i| (i as f64, if i == 5_432 { 9.0 } else { 0.0 }))
            .collect();
        let d = decimate(&pts, 100);
        assert!(d.len() <= 202);
        assert!(d.iter().any(|p| p.1 == 9.0));
    }

    #[test]
    fn renders_every_series_and_escapes() {
        let c = Chart {
            title: "a < b",
            x_label: "t (s)",
            y_label: "m",
            series: vec![
                Series {
                    label: "heave",
                    color: "black",
                    dashed: false,
                    points: vec![(0.0, 0.0), (1.0, 1.0)],
                },
                Series {
                    label: "load",
                    color: "red",
                    dashed: true,
                    points: vec![(0.0, 0.1), (1.0, f64::NAN)],
                },
            ],
            log_x: false,
            log_y: false,
            widen_earlier: true,
            markers: vec![(0.5, "swap".into())],
        };
        let s = c.render();
        assert_eq!(s.matches("<polyline").count(), 2);
        assert!(s.contains("a &lt; b") && s.contains("swap") && s.ends_with("</svg>\n"));
    }
}
