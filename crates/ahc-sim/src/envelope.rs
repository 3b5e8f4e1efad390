//! An operability envelope: one compensator, one measuring unit, over a grid of JONSWAP seas
//! (significant height × peak period, several seeds each), every run on its own core (rayon).
//! What a user qualifies a compensator for is a range of sea states, not one record.
//!
//! Each run is the template [`Run`] with its heave replaced by the cell's sea, unscaled (the
//! height is the sea's own), and is deterministic: the results are the same whatever the number
//! of threads (a test). On a vessel template (a scenario's `[vessel]`) the cell's sea is the
//! waves the ship meets, the ship, its unit and its sheave kept; and the grid may run over the
//! waves' headings too (head, bow, beam seas): where on a ship a lift can be made is a heading
//! as much as a sea state.

use crate::{Run, SimError, Summary, simulate};
use ahc_heave::{HeaveConfig, HeaveSpec, JonswapSpec, Scale};
use rayon::prelude::*;

/// The grid of seas.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// Significant wave heights H_s, m.
    pub heights_m: Vec<f64>,
    /// Peak periods T_p, s.
    pub periods_s: Vec<f64>,
    /// Seeds of the sea's random phases (the same seed, the same sea).
    pub seeds: Vec<u64>,
    /// Length of each run, s.
    pub duration_s: f64,
    /// The waves' headings against the bow, deg (180 head seas), on a vessel template; empty:
    /// the template's own (and the only choice without a vessel).
    pub headings_deg: Vec<f64>,
}

impl Grid {
    /// 5 heights × 6 periods × 3 seeds of 600 s around the paper's sea (a sea state 3 of
    /// H_s ≈ 0.75 m, T_p 8 s, whose measured peak was 0.374 m of heave): from calm to beyond
    /// what the winch's 0.5 m/s of rope can follow.
    pub fn paper_default() -> Self {
        Self {
            heights_m: vec![0.25, 0.5, 0.75, 1.0, 1.5],
            periods_s: vec![5.0, 6.0, 7.0, 8.0, 10.0, 12.0],
            seeds: vec![1, 2, 3],
            duration_s: 600.0,
            headings_deg: Vec::new(),
        }
    }

    /// Checked: at least one height and one period, each finite and > 0, a duration > 0, 1 to
    /// 1000 seeds, headings in [0, 360] deg.
    pub fn check(&self) -> Result<(), GridError> {
        let positive = |v: &[f64]| !v.is_empty() && v.iter().all(|x| x.is_finite() && *x > 0.0);
        let refuse = |field: &'static str, reason: String| Err(GridError { field, reason });
        if let Some(b) = self
            .headings_deg
            .iter()
            .find(|b| !(b.is_finite() && (0.0..=360.0).contains(*b)))
        {
            return refuse("headings", format!("each in [0, 360] deg (got {b})"));
        }
        for (field, v) in [
            ("heights", &self.heights_m[..]),
            ("periods", &self.periods_s[..]),
            ("duration", &[self.duration_s][..]),
        ] {
            if !positive(v) {
                let why = format!("need at least one, each a finite number > 0 (got {v:?})");
                return refuse(field, why);
            }
        }
        if self.seeds.is_empty() || self.seeds.len() > 1000 {
            return refuse("seeds", format!("1 to 1000 (got {})", self.seeds.len()));
        }
        Ok(())
    }

    pub fn runs(&self) -> usize {
        self.headings().len() * self.heights_m.len() * self.periods_s.len() * self.seeds.len()
    }

    /// The headings the grid runs over (`None`: the template's own).
    pub fn headings(&self) -> Vec<Option<f64>> {
        match self.headings_deg.is_empty() {
            true => vec![None],
            false => self.headings_deg.iter().copied().map(Some).collect(),
        }
    }

    /// Every (heading, H_s, T_p, seed), headings outermost, then heights.
    fn points(&self) -> Vec<(Option<f64>, f64, f64, u64)> {
        let mut v = Vec::with_capacity(self.runs());
        for b in self.headings() {
            for &h in &self.heights_m {
                for &t in &self.periods_s {
                    for &s in &self.seeds {
                        v.push((b, h, t, s));
                    }
                }
            }
        }
        v
    }
}

/// A grid refused by [`Grid::check`]: the setting and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {reason}")]
pub struct GridError {
    pub field: &'static str,
    pub reason: String,
}

/// The heave of a cell: the sea (H_s, T_p, seed); on a vessel template the waves the ship meets
/// from `heading_deg` (`None`: the template's), the ship, its unit and its sheave kept.
pub fn cell_heave(template: &HeaveSpec, sea: JonswapSpec, heading_deg: Option<f64>) -> HeaveSpec {
    match template {
        HeaveSpec::Vessel(v) => HeaveSpec::Vessel(Box::new(ahc_heave::VesselSpec {
            sea,
            wave_heading_deg: heading_deg.unwrap_or(v.wave_heading_deg),
            ..(**v).clone()
        })),
        _ => HeaveSpec::Jonswap(sea),
    }
}

/// The winch's limits a run may reach.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Rope speed at n_max, m/s.
    pub rope_speed_m_s: f64,
    /// Piston stroke at full displacement, m.
    pub piston_m: f64,
    /// Rated valve current, A.
    pub valve_a: f64,
}

impl Limits {
    pub fn of(plant: &ahc_plant::Plant) -> Self {
        Self {
            rope_speed_m_s: plant.max_rope_speed_m_s(),
            piston_m: plant.params().x_gmax_m,
            valve_a: plant.params().i_max_a,
        }
    }
}

/// Which limits a run reached (within 1 % of it; the valve: saturated at any tick).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Reached {
    pub rope_speed: bool,
    pub piston_stroke: bool,
    pub valve: bool,
}

/// One run of the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct GridRun {
    /// The waves' heading, deg (`None`: the template's own).
    pub heading_deg: Option<f64>,
    pub hs_m: f64,
    pub tp_s: f64,
    pub seed: u64,
    /// `Err`: the run diverged (said why); the rest of the grid goes on.
    pub summary: Result<Summary, String>,
    /// Largest |rope speed| (m/s) and |piston| (m) over the run.
    pub peak_rope_speed_m_s: f64,
    pub peak_piston_m: f64,
    pub reached: Reached,
}

/// One sea state over its seeds.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    /// The waves' heading, deg (`None`: the template's own).
    pub heading_deg: Option<f64>,
    /// Significant height, m, and peak period, s.
    pub hs_m: f64,
    pub tp_s: f64,
    /// ζ: mean and smallest over the seeds; Δmax: largest; `None` if any run diverged.
    pub zeta_mean: Option<f64>,
    pub zeta_min: Option<f64>,
    pub delta_max_m: Option<f64>,
    /// Seeds in which each limit was reached: rope speed, piston stroke, valve.
    pub reached: [usize; 3],
    /// Seeds whose run diverged.
    pub diverged: usize,
}

/// The runs of `grid` (in its order, as [`run_grid`] gives them) by sea state, over their seeds.
pub fn cells(grid: &Grid, runs: &[GridRun]) -> Vec<Cell> {
    runs.chunks(grid.seeds.len())
        .map(|seeds| {
            let ok: Vec<_> = seeds
                .iter()
                .filter_map(|r| r.summary.as_ref().ok())
                .collect();
            let all = ok.len() == seeds.len();
            let zetas: Vec<f64> = ok.iter().map(|s| s.compensation.zeta).collect();
            let count = |f: fn(&GridRun) -> bool| seeds.iter().filter(|r| f(r)).count();
            Cell {
                heading_deg: seeds[0].heading_deg,
                hs_m: seeds[0].hs_m,
                tp_s: seeds[0].tp_s,
                zeta_mean: all.then(|| zetas.iter().sum::<f64>() / zetas.len() as f64),
                zeta_min: all.then(|| zetas.iter().copied().fold(f64::INFINITY, f64::min)),
                delta_max_m: all.then(|| {
                    ok.iter()
                        .map(|s| s.compensation.delta_max_m)
                        .fold(0.0, f64::max)
                }),
                reached: [
                    count(|r| r.reached.rope_speed),
                    count(|r| r.reached.piston_stroke),
                    count(|r| r.reached.valve),
                ],
                diverged: seeds.len() - ok.len(),
            }
        })
        .collect()
}

impl Cell {
    /// The letters of the limits reached in a cell: S rope speed, X piston stroke, V valve; `!`
    /// if a run diverged.
    pub fn flags(&self) -> String {
        let c = self;
        let mut f = String::new();
        for (n, letter) in c.reached.iter().zip(["S", "X", "V"]) {
            if *n > 0 {
                f.push_str(letter);
            }
        }
        if c.diverged > 0 {
            f.push('!');
        }
        f
    }
}

/// Runs `template` on every sea of `grid`, on rayon's threads; `done` is called after each run
/// (from the thread that ran it). The result is in the order of the grid, whatever the threads.
pub fn run_grid(template: &Run, grid: &Grid, done: impl Fn() + Sync) -> Vec<GridRun> {
    let limits = Limits::of(&template.plant);
    let rope_ratio = template.plant.rope_ratio();
    grid.points()
        .into_par_iter()
        .map(|(heading_deg, hs_m, tp_s, seed)| {
            let sea = JonswapSpec::new(hs_m, tp_s, seed);
            let run = Run {
                heave: HeaveConfig {
                    spec: cell_heave(&template.heave.spec, sea, heading_deg),
                    scale: Scale::Factor(1.0),
                    duration_s: grid.duration_s,
                    ..template.heave.clone()
                },
                ..template.clone()
            };
            let (mut speed, mut piston) = (0.0f64, 0.0f64);
            let summary = simulate(&run, grid.duration_s, |r| {
                speed = speed.max(r.winch_speed_rad_s.abs() * rope_ratio);
                piston = piston.max(r.piston_m.abs());
            })
            .map_err(|e: SimError| e.to_string());
            done();
            let saturated = summary
                .as_ref()
                .is_ok_and(|s| s.valve_saturated_fraction > 0.0);
            GridRun {
                heading_deg,
                hs_m,
                tp_s,
                seed,
                summary,
                peak_rope_speed_m_s: speed,
                peak_piston_m: piston,
                reached: Reached {
                    rope_speed: speed >= 0.99 * limits.rope_speed_m_s,
                    piston_stroke: piston >= 0.99 * limits.piston_m,
                    valve: saturated,
                },
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_grid_is_checked_and_a_bad_setting_named() {
        let ok = Grid::paper_default();
        assert_eq!(ok.check(), Ok(()));
        let bad = [
            Grid {
                heights_m: vec![],
                ..ok.clone()
            },
            Grid {
                periods_s: vec![8.0, f64::NAN],
                ..ok.clone()
            },
            Grid {
                duration_s: 0.0,
                ..ok.clone()
            },
            Grid {
                seeds: vec![],
                ..ok.clone()
            },
            Grid {
                headings_deg: vec![180.0, -1.0],
                ..ok.clone()
            },
        ];
        let fields: Vec<_> = bad.iter().map(|g| g.check().unwrap_err().field).collect();
        assert_eq!(
            fields,
            ["heights", "periods", "duration", "seeds", "headings"]
        );
    }

    fn run(hs_m: f64, seed: u64, zeta: Option<f64>, reached: Reached) -> GridRun {
        let summary = zeta
            .map(|z| {
                let mut s = Summary::default();
                s.compensation.zeta = z;
                s.compensation.delta_max_m = 0.1 * seed as f64;
                s
            })
            .ok_or_else(|| "diverged".to_string());
        GridRun {
            heading_deg: None,
            hs_m,
            tp_s: 8.0,
            seed,
            summary,
            peak_rope_speed_m_s: 0.0,
            peak_piston_m: 0.0,
            reached,
        }
    }

    /// A cell is its seeds: ζ's mean and least, Δmax's largest, the limits counted by seed; one
    /// diverged seed leaves the figures unknown, not those of the others.
    #[test]
    fn a_cell_summarises_its_seeds_and_a_diverged_one_leaves_it_unknown() {
        let grid = Grid {
            heights_m: vec![1.0, 2.0],
            periods_s: vec![8.0],
            seeds: vec![1, 2],
            duration_s: 60.0,
            headings_deg: Vec::new(),
        };
        let speed = Reached {
            rope_speed: true,
            ..Reached::default()
        };
        let runs = [
            run(1.0, 1, Some(0.9), Reached::default()),
            run(1.0, 2, Some(0.8), speed),
            run(2.0, 1, Some(0.7), speed),
            run(2.0, 2, None, Reached::default()),
        ];
        let c = cells(&grid, &runs);
        assert_eq!(c.len(), 2);
        assert!((c[0].zeta_mean.unwrap() - 0.85).abs() < 1e-12);
        assert_eq!((c[0].zeta_min, c[0].delta_max_m), (Some(0.8), Some(0.2)));
        assert_eq!((c[0].reached, c[0].flags().as_str()), ([1, 0, 0], "S"));
        assert_eq!(
            (c[1].zeta_mean, c[1].delta_max_m, c[1].diverged),
            (None, None, 1)
        );
        assert_eq!(c[1].flags(), "S!");
    }
}
