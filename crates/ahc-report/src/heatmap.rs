//! Heat maps of a value over a grid (`ahc envelope`'s ζ and Δmax over sea states), as one
//! self-contained SVG: a panel per map, a cell per grid point with its value written in it and
//! the letters of the limits it reached.

use std::fmt::Write as _;

/// One panel.
#[derive(Debug, Clone)]
pub struct HeatMap {
    pub title: String,
    /// Row labels, top to bottom, and what they are.
    pub rows: Vec<String>,
    pub row_axis: String,
    /// Column labels, left to right, and what they are.
    pub cols: Vec<String>,
    pub col_axis: String,
    /// `[row][col]`: the value (`None`: no result), its text and its flags.
    pub values: Vec<Vec<Option<f64>>>,
    pub text: Vec<Vec<String>>,
    pub flags: Vec<Vec<String>>,
    /// The colour scale: `good` is green, `bad` red (either order).
    pub good: f64,
    pub bad: f64,
}

const CELL_W: f64 = 74.0;
const CELL_H: f64 = 46.0;
const LEFT: f64 = 70.0;
const TOP: f64 = 56.0;

impl HeatMap {
    /// Wide enough for its cells and for its title (≈ 8.5 px a character at 15 px).
    fn width(&self) -> f64 {
        let cells = LEFT + CELL_W * self.cols.len() as f64 + 20.0;
        cells.max(LEFT + 8.5 * self.title.chars().count() as f64 + 20.0)
    }

    fn height(&self) -> f64 {
        TOP + CELL_H * self.rows.len() as f64 + 46.0
    }

    /// Green at `good` through yellow to red at `bad`; grey for no value.
    fn colour(&self, v: Option<f64>) -> String {
        let Some(v) = v.filter(|v| v.is_finite()) else {
            return "#bbbbbb".into();
        };
        let f = ((v - self.good) / (self.bad - self.good)).clamp(0.0, 1.0);
        let (r, g) = if f < 0.5 {
            (255.0 * 2.0 * f, 200.0)
        } else {
            (255.0, 200.0 * 2.0 * (1.0 - f))
        };
        format!("rgb({:.0},{:.0},90)", r.min(255.0), g)
    }

    /// The panel, drawn from (x0, 0).
    fn draw(&self, out: &mut String, x0: f64) {
        let _ = writeln!(
            out,
            r#"<text x="{}" y="22" font-size="15" font-weight="bold">{}</text>"#,
            x0 + LEFT,
            esc(&self.title)
        );
        for (i, row) in self.rows.iter().enumerate() {
            let y = TOP + CELL_H * i as f64;
            let _ = writeln!(
                out,
                r#"<text x="{}" y="{}" font-size="12" text-anchor="end">{}</text>"#,
                x0 + LEFT - 6.0,
                y + CELL_H / 2.0 + 4.0,
                esc(row)
            );
            for (j, _) in self.cols.iter().enumerate() {
                let x = x0 + LEFT + CELL_W * j as f64;
                let _ = writeln!(
                    out,
                    r##"<rect x="{x}" y="{y}" width="{CELL_W}" height="{CELL_H}" fill="{}" stroke="#ffffff"/>"##,
                    self.colour(self.values[i][j])
                );
                let _ = writeln!(
                    out,
                    r#"<text x="{}" y="{}" font-size="12" text-anchor="middle">{}</text>"#,
                    x + CELL_W / 2.0,
                    y + 20.0,
                    esc(&self.text[i][j])
                );
                if !self.flags[i][j].is_empty() {
                    let _ = writeln!(
                        out,
                        r#"<text x="{}" y="{}" font-size="11" font-weight="bold" text-anchor="middle">{}</text>"#,
                        x + CELL_W / 2.0,
                        y + 36.0,
                        esc(&self.flags[i][j])
                    );
                }
            }
        }
        let y = TOP + CELL_H * self.rows.len() as f64;
        for (j, col) in self.cols.iter().enumerate() {
            let _ = writeln!(
                out,
                r#"<text x="{}" y="{}" font-size="12" text-anchor="middle">{}</text>"#,
                x0 + LEFT + CELL_W * (j as f64 + 0.5),
                y + 16.0,
                esc(col)
            );
        }
        let _ = writeln!(
            out,
            r#"<text x="{}" y="{}" font-size="12" text-anchor="middle">{}</text>"#,
            x0 + LEFT + CELL_W * self.cols.len() as f64 / 2.0,
            y + 34.0,
            esc(&self.col_axis)
        );
        let _ = writeln!(
            out,
            r#"<text x="{}" y="{}" font-size="12" transform="rotate(-90 {} {})" text-anchor="middle">{}</text>"#,
            x0 + 14.0,
            TOP + CELL_H * self.rows.len() as f64 / 2.0,
            x0 + 14.0,
            TOP + CELL_H * self.rows.len() as f64 / 2.0,
            esc(&self.row_axis)
        );
    }
}

/// The panels side by side, and notes under them (the flags' meaning), a line per `\n`.
pub fn render(panels: &[HeatMap], note: &str) -> String {
    let lines: Vec<&str> = note.lines().collect();
    // (≈ 6.5 px a character of the 12 px notes.)
    let longest = lines.iter().map(|l| l.chars().count()).max().unwrap_or(0);
    let width = panels
        .iter()
        .map(HeatMap::width)
        .sum::<f64>()
        .max(LEFT + 6.5 * longest as f64 + 20.0);
    let panels_h = panels.iter().map(HeatMap::height).fold(0.0, f64::max);
    let height = panels_h + 8.0 + 16.0 * lines.len() as f64;
    let mut out = String::new();
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" font-family="sans-serif">"#
    );
    let _ = writeln!(
        out,
        r##"<rect width="100%" height="100%" fill="#ffffff"/>"##
    );
    let mut x0 = 0.0;
    for p in panels {
        p.draw(&mut out, x0);
        x0 += p.width();
    }
    for (i, line) in lines.iter().enumerate() {
        let _ = writeln!(
            out,
            r#"<text x="{LEFT}" y="{:.0}" font-size="12">{}</text>"#,
            panels_h + 4.0 + 16.0 * i as f64,
            esc(line)
        );
    }
    out.push_str("</svg>\n");
    out
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
