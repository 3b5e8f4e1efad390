//! An operability envelope's outputs (`ahc envelope`, the grid run by `ahc_sim::envelope`):
//! `envelope.json` (every run and every cell, with the grid and the winch's limits), one table and
//! one heat map per heading.

use crate::heatmap::{EnvelopeOf, SeaState};
use ahc_sim::envelope::{Cell, Grid, GridRun, Limits};
use serde_json::json;
use std::path::Path;

/// One envelope as run: what it was of, its results, and how long it took.
pub struct Envelope<'a> {
    pub controller: &'a str,
    pub scenario: &'a str,
    /// The plant's integrator, by name.
    pub integrator: &'a str,
    pub grid: &'a Grid,
    /// The template's evaluation start, s.
    pub eval_start_s: f64,
    pub limits: Limits,
    pub runs: &'a [GridRun],
    pub cells: &'a [Cell],
    /// Wall time of the grid, s, and the threads it ran on.
    pub wall_s: f64,
    pub threads: usize,
}

impl Envelope<'_> {
    /// `envelope.json`, written then renamed.
    pub fn write_json(&self, out: &Path) -> Result<(), crate::ReportError> {
        let path = out.join("envelope.json");
        let doc =
            serde_json::to_string_pretty(&self.json()).map_err(|e| crate::ReportError::Io {
                path: path.clone(),
                source: std::io::Error::other(e),
            })?;
        crate::write_atomic(&path, doc.as_bytes())
    }

    fn json(&self) -> serde_json::Value {
        let (g, l) = (self.grid, self.limits);
        json!({
            "controller": self.controller,
            "scenario": self.scenario,
            "integrator": self.integrator,
            "grid": { "heights_m": g.heights_m, "periods_s": g.periods_s, "seeds": g.seeds, "duration_s": g.duration_s, "headings_deg": g.headings_deg },
            "eval_start_s": self.eval_start_s,
            "limits": { "rope_speed_m_s": l.rope_speed_m_s, "piston_stroke_m": l.piston_m, "valve_a": l.valve_a },
            "cells": self.cells.iter().map(cell_json).collect::<Vec<_>>(),
            "runs": self.runs.iter().map(run_json).collect::<Vec<_>>(),
            "wall_s": self.wall_s,
            "threads": self.threads,
        })
    }

    /// Each heading's cells (the grid runs heading by heading; `None`: the template's own).
    pub fn by_heading(&self) -> impl Iterator<Item = (Option<f64>, &[Cell])> {
        let headings = self.grid.headings();
        let per_heading = self.cells.len() / headings.len();
        headings.into_iter().zip(self.cells.chunks(per_heading))
    }

    /// The scenario, with the heading the cells are for.
    fn label(&self, heading: Option<f64>) -> String {
        match heading {
            None => self.scenario.to_string(),
            Some(b) => format!("{}, waves from {b}°", self.scenario),
        }
    }

    /// The heat map of one heading's cells ([`crate::heatmap::envelope`]).
    pub fn heat_map(&self, heading: Option<f64>, cells: &[Cell]) -> String {
        let g = self.grid;
        let seas: Vec<SeaState> = cells
            .iter()
            .map(|c| SeaState {
                zeta_mean: c.zeta_mean,
                delta_max_m: c.delta_max_m,
                flags: c.flags(),
            })
            .collect();
        let of = EnvelopeOf {
            heights_m: &g.heights_m,
            periods_s: &g.periods_s,
            seeds: g.seeds.len(),
            duration_s: g.duration_s,
            controller: self.controller,
            scenario: &self.label(heading),
        };
        crate::heatmap::envelope(&of, &seas)
    }

    /// One heading's table: ζ and Δmax by H_s (rows) and T_p (columns), the limits reached.
    pub fn table(&self, heading: Option<f64>, cells: &[Cell]) -> String {
        let g = self.grid;
        let mut t = format!(
            "{}: ζ (mean over seeds) and Δmax (largest), by Hs (rows) and Tp (columns); S/X/V: limits reached\n",
            self.label(heading)
        );
        t += &format!("{:>8}", "Hs \\ Tp");
        for p in &g.periods_s {
            t += &format!(" {:>16}", format!("{p} s"));
        }
        t.push('\n');
        for (i, h) in g.heights_m.iter().enumerate() {
            t += &format!("{:>8}", format!("{h} m"));
            for c in &cells[i * g.periods_s.len()..(i + 1) * g.periods_s.len()] {
                let v = match (c.zeta_mean, c.delta_max_m) {
                    (Some(z), Some(d)) => {
                        format!("{:.1}% {:.0}mm {}", 100.0 * z, 1e3 * d, c.flags())
                    }
                    _ => format!("diverged {}", c.flags()),
                };
                t += &format!(" {v:>16}");
            }
            t.push('\n');
        }
        t
    }
}

fn run_json(r: &GridRun) -> serde_json::Value {
    let s = r.summary.as_ref().ok();
    json!({
        "heading_deg": r.heading_deg, "hs_m": r.hs_m, "tp_s": r.tp_s, "seed": r.seed,
        "zeta": s.map(|s| s.compensation.zeta),
        "delta_max_m": s.map(|s| s.compensation.delta_max_m),
        "zeta_measured": s.and_then(|s| s.compensation_measured.map(|c| c.zeta)),
        "valve_saturated_fraction": s.map(|s| s.valve_saturated_fraction),
        "peak_rope_speed_m_s": r.peak_rope_speed_m_s,
        "peak_piston_m": r.peak_piston_m,
        "reached": { "rope_speed": r.reached.rope_speed, "piston_stroke": r.reached.piston_stroke, "valve": r.reached.valve },
        "diverged": r.summary.as_ref().err(),
    })
}

fn cell_json(c: &Cell) -> serde_json::Value {
    json!({
        "heading_deg": c.heading_deg, "hs_m": c.hs_m, "tp_s": c.tp_s, "zeta_mean": c.zeta_mean, "zeta_min": c.zeta_min,
        "delta_max_m": c.delta_max_m,
        "seeds_reaching": { "rope_speed": c.reached[0], "piston_stroke": c.reached[1], "valve": c.reached[2] },
        "seeds_diverged": c.diverged,
    })
}
