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
/// What an operability envelope's map is of (`ahc envelope`): its grid of heights H_s, m, and
/// peak periods T_p, s, the seeds per sea state, each run's length, s, the controller and the
/// scenario whose unit measured the heave.
#[derive(Debug, Clone)]
pub struct EnvelopeOf<'a> {
    pub heights_m: &'a [f64],
    pub periods_s: &'a [f64],
    pub seeds: usize,
    pub duration_s: f64,
    pub controller: &'a str,
    pub scenario: &'a str,
}

/// One sea state of the envelope over its seeds: ζ's mean, Δmax's largest, m (`None`: a run
/// diverged), and the letters of the limits reached.
#[derive(Debug, Clone, PartialEq)]
pub struct SeaState {
    pub zeta_mean: Option<f64>,
    pub delta_max_m: Option<f64>,
    pub flags: String,
}

/// The envelope's two panels, ζ (mean over the seeds) and Δmax (largest over the seeds), heights
/// upwards; `cells` in the grid's order, heights outermost.
pub fn envelope(of: &EnvelopeOf, cells: &[SeaState]) -> String {
    let (nr, nc) = (of.heights_m.len(), of.periods_s.len());
    // Row 0 of the map is the largest height.
    let at = |i: usize, j: usize| &cells[(nr - 1 - i) * nc + j];
    let grid = |f: &dyn Fn(&SeaState) -> String| -> Vec<Vec<String>> {
        (0..nr)
            .map(|i| (0..nc).map(|j| f(at(i, j))).collect())
            .collect()
    };
    let panel = |title: String,
                 value: &dyn Fn(&SeaState) -> Option<f64>,
                 text: &dyn Fn(f64) -> String,
                 good: f64,
                 bad: f64| HeatMap {
        title,
        rows: (0..nr)
            .map(|i| format!("{} m", of.heights_m[nr - 1 - i]))
            .collect(),
        row_axis: "significant height Hs".into(),
        cols: of.periods_s.iter().map(|t| format!("{t} s")).collect(),
        col_axis: "peak period Tp".into(),
        values: (0..nr)
            .map(|i| (0..nc).map(|j| value(at(i, j))).collect())
            .collect(),
        text: grid(&|c| value(c).map_or("—".into(), text)),
        flags: grid(&|c| c.flags.clone()),
        good,
        bad,
    };
    let zeta = panel(
        format!(
            "ζ against the true heave, mean of {} seeds ({})",
            of.seeds, of.controller
        ),
        &|c| c.zeta_mean,
        &|v| format!("{:.1} %", 100.0 * v),
        1.0,
        0.8,
    );
    let delta = panel(
        format!("Δmax, largest of {} seeds", of.seeds),
        &|c| c.delta_max_m,
        &|v| format!("{:.0} mm", 1e3 * v),
        0.0,
        0.2,
    );
    render(
        &[zeta, delta],
        &format!(
            "{} s per run, the heave measured by the unit of scenario '{}', scored against the true heave.\nLimits reached in at least one seed: S rope speed (n_max), X piston stroke (x_gmax), V valve current (I_max); ! a run diverged.",
            of.duration_s, of.scenario
        ),
    )
}
