//! A vessel's transfer functions from a table (issue 29 item 1, the optional part): a
//! hydrodynamic code's response amplitude operators, amplitude and phase per wave frequency and
//! heading, in place of the closed form, so that a user can bring their own vessel.
//!
//! The file (CSV, `#` starts a comment line; `scripts/vessel-rao-table.py` writes one from
//! capytaine, a BEM code):
//!
//! ```text
//! omega_rad_s,heading_deg,heave_amp_m_per_m,heave_phase_deg,roll_amp_deg_per_m,roll_phase_deg,pitch_amp_deg_per_m,pitch_phase_deg
//! ```
//!
//! Conventions, this project's (`crate::vessel`): the heading is where the waves come against
//! the bow as `[vessel] wave_heading_deg` (180 head seas, 90 beam seas from starboard), the
//! frequency the wave's at zero speed; roll is port up, pitch bow down, heave up, each per metre
//! of wave amplitude; the phase is the response's lead over the wave elevation at the ship
//! frame's origin, so the response to `a cos(ω t + ε)` is `|H| a cos(ω t + ε + phase)`. (A code
//! that writes `e^{-iωt}` phasors, capytaine among them, has the opposite sign of phase.)
//!
//! Between rows the complex value is interpolated linearly in frequency, then in heading.
//! Below the table's lowest frequency its lowest row holds (long waves: the hull follows the
//! surface); above its highest the response is 0 (short waves average out over the hull). A
//! heading outside the table's range is refused at load, not extrapolated.

use crate::vessel::{C64, Raos};

/// One table: a grid of `omega` × `headings`, complete.
#[derive(Debug, Clone, PartialEq)]
pub struct RaoTable {
    /// Wave frequencies, rad/s, increasing.
    omega: Vec<f64>,
    /// Headings, deg, increasing.
    headings_deg: Vec<f64>,
    /// By heading, then frequency.
    values: Vec<Raos>,
}

/// The header a table's first line must be.
pub const RAO_HEADER: &str = "omega_rad_s,heading_deg,heave_amp_m_per_m,heave_phase_deg,roll_amp_deg_per_m,roll_phase_deg,pitch_amp_deg_per_m,pitch_phase_deg";

/// Why a table was refused: the line (1-based, 0 for the whole file) and the reason.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}: {reason}")]
pub struct RaoError {
    pub line: usize,
    pub reason: String,
}

fn refuse(line: usize, reason: impl Into<String>) -> RaoError {
    RaoError {
        line,
        reason: reason.into(),
    }
}

/// `amp ∠ phase_deg` as a complex number, amplitude scaled by `k`.
fn polar(amp: f64, phase_deg: f64, k: f64) -> C64 {
    let (s, c) = phase_deg.to_radians().sin_cos();
    C64::new(amp * k * c, amp * k * s)
}

fn lerp(a: C64, b: C64, w: f64) -> C64 {
    C64::new(a.re + w * (b.re - a.re), a.im + w * (b.im - a.im))
}

fn lerp_raos(a: &Raos, b: &Raos, w: f64) -> Raos {
    Raos {
        heave: lerp(a.heave, b.heave, w),
        pitch: lerp(a.pitch, b.pitch, w),
        roll: lerp(a.roll, b.roll, w),
    }
}

/// The index `i` and weight `w` of `x` between `xs[i]` and `xs[i + 1]` (`xs` increasing, ≥ 2).
fn bracket(xs: &[f64], x: f64) -> (usize, f64) {
    let i = xs.partition_point(|v| *v <= x).clamp(1, xs.len() - 1) - 1;
    (i, ((x - xs[i]) / (xs[i + 1] - xs[i])).clamp(0.0, 1.0))
}

impl RaoTable {
    /// Parses and checks a table (module docs): the header, eight finite numbers a line, the
    /// amplitudes ≥ 0, the frequencies > 0, every heading with the same frequencies, at least
    /// two of each.
    pub fn parse(text: &str) -> Result<Self, RaoError> {
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.trim()))
            .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
        match lines.next() {
            Some((_, h)) if h == RAO_HEADER => {}
            Some((n, _)) => return Err(refuse(n, format!("the header must be {RAO_HEADER}"))),
            None => return Err(refuse(0, "no header, no rows")),
        }
        let mut rows: Vec<(f64, f64, Raos)> = Vec::new();
        for (n, l) in lines {
            let v: Vec<f64> = l
                .split(',')
                .map(|f| f.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|e| refuse(n, format!("not a number: {e}")))?;
            let [w, beta, ha, hp, ra, rp, pa, pp] = v[..] else {
                return Err(refuse(n, format!("{} fields, not 8", v.len())));
            };
            if v.iter().any(|x| !x.is_finite()) {
                return Err(refuse(n, "every field must be finite"));
            }
            if w <= 0.0 || ha < 0.0 || ra < 0.0 || pa < 0.0 {
                return Err(refuse(n, "frequency > 0 and amplitudes ≥ 0"));
            }
            let deg = 1f64.to_radians();
            let raos = Raos {
                heave: polar(ha, hp, 1.0),
                roll: polar(ra, rp, deg),
                pitch: polar(pa, pp, deg),
            };
            rows.push((beta, w, raos));
        }
        Self::grid(rows)
    }

    /// The rows as a grid, sorted by heading then frequency; refused if it is not complete.
    fn grid(mut rows: Vec<(f64, f64, Raos)>) -> Result<Self, RaoError> {
        rows.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
        let mut headings_deg: Vec<f64> = rows.iter().map(|r| r.0).collect();
        headings_deg.dedup();
        let omega: Vec<f64> = rows
            .iter()
            .take_while(|r| r.0 == headings_deg[0])
            .map(|r| r.1)
            .collect();
        if headings_deg.len() < 2 || omega.len() < 2 {
            return Err(refuse(0, "at least two headings and two frequencies"));
        }
        if omega.windows(2).any(|p| p[0] == p[1]) {
            return Err(refuse(0, "a frequency is given twice for one heading"));
        }
        for (j, b) in headings_deg.iter().enumerate() {
            let ws = rows[j * omega.len()..].iter().take(omega.len());
            if rows.len() != headings_deg.len() * omega.len()
                || ws.map(|r| (r.0, r.1)).ne(omega.iter().map(|w| (*b, *w)))
            {
                return Err(refuse(
                    0,
                    format!(
                        "heading {b}°: not the same frequencies as heading {}°",
                        headings_deg[0]
                    ),
                ));
            }
        }
        Ok(Self {
            omega,
            headings_deg,
            values: rows.into_iter().map(|r| r.2).collect(),
        })
    }

    /// The range of headings the table covers, deg.
    pub fn headings_deg(&self) -> (f64, f64) {
        (
            self.headings_deg[0],
            self.headings_deg[self.headings_deg.len() - 1],
        )
    }

    /// The transfer functions at wave frequency `omega` [rad/s] and heading `heading_deg`
    /// (inside [`Self::headings_deg`]; clamped to it otherwise).
    pub fn at(&self, omega: f64, heading_deg: f64) -> Raos {
        let n = self.omega.len();
        if omega > self.omega[n - 1] {
            return Raos::default();
        }
        let (i, wi) = bracket(&self.omega, omega.max(self.omega[0]));
        let (j, wj) = bracket(&self.headings_deg, heading_deg);
        let row = |j: usize| {
            let r = &self.values[j * n..(j + 1) * n];
            lerp_raos(&r[i], &r[i + 1], wi)
        };
        lerp_raos(&row(j), &row(j + 1), wj)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A table of the closed form written with this module's conventions.
    pub(crate) fn closed_form_table(hull: &crate::vessel::Hull, headings: &[f64]) -> String {
        let mut t = format!("# the closed form\n{RAO_HEADER}\n");
        for b in headings {
            for i in 1..=300 {
                let w = 0.01 * i as f64;
                let r = crate::vessel::raos(hull, w, b.to_radians(), 0.0);
                let p =
                    |c: C64, k: f64| format!("{},{}", c.abs() * k, c.im.atan2(c.re).to_degrees());
                let deg = 1f64.to_degrees();
                t += &format!(
                    "{w},{b},{},{},{}\n",
                    p(r.heave, 1.0),
                    p(r.roll, deg),
                    p(r.pitch, deg)
                );
            }
        }
        t
    }

    /// The closed form written as a table and read back gives the closed form between its rows
    /// (to the interpolation's error), 0 above its last frequency, its first row below.
    #[test]
    fn a_table_of_the_closed_form_reads_back_as_the_closed_form() {
        let hull = crate::ship::test_spec(180.0).hull;
        let t = RaoTable::parse(&closed_form_table(&hull, &[135.0, 150.0, 165.0, 180.0])).unwrap();
        assert_eq!(t.headings_deg(), (135.0, 180.0));
        for (w, b) in [(0.405, 150.0), (0.72, 165.0), (0.9, 180.0), (1.234, 135.0)] {
            let (x, y) = (
                t.at(w, b),
                crate::vessel::raos(&hull, w, b.to_radians(), 0.0),
            );
            for (a, e) in [(x.heave, y.heave), (x.pitch, y.pitch), (x.roll, y.roll)] {
                let err = C64::new(a.re - e.re, a.im - e.im).abs();
                assert!(err <= 1e-2 * e.abs() + 1e-5, "ω {w} β {b}: {a:?} vs {e:?}");
            }
        }
        assert_eq!(t.at(3.5, 180.0), Raos::default());
        assert_eq!(t.at(0.001, 180.0), t.at(0.01, 180.0));
    }

    /// A vessel on the closed form's table moves as on the closed form (each degree of freedom
    /// within 1 % of its RMS over a minute); with a table, a heading outside it and a speed are
    /// refused.
    #[test]
    fn a_vessel_on_the_closed_form_table_moves_as_on_the_closed_form() {
        use crate::ship::{ShipSea, test_spec};
        let spec = test_spec(150.0);
        let table = RaoTable::parse(&closed_form_table(&spec.hull, &[135.0, 150.0, 165.0]));
        let with = crate::VesselSpec {
            rao: Some(std::sync::Arc::new(table.unwrap())),
            ..spec.clone()
        };
        let (mut a, mut b) = (
            ShipSea::new(&spec, 1e-3).unwrap(),
            ShipSea::new(&with, 1e-3).unwrap(),
        );
        let (mut rms, mut diff) = ([0.0; 3], [0.0; 3]);
        for _ in 0..60_000 {
            let (x, y) = (a.next_pair().0, b.next_pair().0);
            for (i, (p, q)) in [(x.heave, y.heave), (x.pitch, y.pitch), (x.roll, y.roll)]
                .into_iter()
                .enumerate()
            {
                rms[i] += p.pos_m * p.pos_m;
                diff[i] += (p.pos_m - q.pos_m).powi(2);
            }
        }
        for i in 0..3 {
            assert!(
                diff[i].sqrt() <= 0.01 * rms[i].sqrt(),
                "dof {i}: {diff:?} {rms:?}"
            );
        }
        let outside = crate::VesselSpec {
            wave_heading_deg: 180.0,
            ..with.clone()
        };
        let e = ShipSea::new(&outside, 1e-3).unwrap_err().to_string();
        assert!(e.contains("outside the headings of the rao table"), "{e}");
        let moving = crate::VesselSpec {
            speed_m_s: 2.0,
            ..with
        };
        let e = ShipSea::new(&moving, 1e-3).unwrap_err().to_string();
        assert!(e.contains("must be 0 with a rao table"), "{e}");
    }

    #[test]
    fn a_table_that_is_not_a_grid_is_refused_with_its_line() {
        let ok = format!("{RAO_HEADER}\n0.5,180,1,0,0,0,1,90\n1.0,180,0.5,0,0,0,1,90\n");
        let more = "0.5,150,1,0,0,0,1,90\n1.0,150,0.5,0,0,0,1,90\n";
        assert!(RaoTable::parse(&format!("{ok}{more}")).is_ok());
        for (text, expect) in [
            ("omega,heading\n".to_string(), "line 1: the header must be"),
            (
                format!("{ok}0.5,150,1,0,0,0,1\n"),
                "line 4: 7 fields, not 8",
            ),
            (
                format!("{ok}0.5,150,-1,0,0,0,1,90\n"),
                "line 4: frequency > 0 and amplitudes",
            ),
            (
                format!("{ok}0.5,150,x,0,0,0,1,90\n"),
                "line 4: not a number",
            ),
            (
                format!("{ok}0.5,150,1,0,0,0,1,90\n0.7,150,1,0,0,0,1,90\n"),
                "heading 180°: not the same frequencies as heading 150°",
            ),
            (ok.clone(), "at least two headings"),
        ] {
            let e = RaoTable::parse(&text).unwrap_err().to_string();
            assert!(e.contains(expect), "{e}");
        }
    }
}
