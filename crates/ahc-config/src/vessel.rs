//! A scenario's `[vessel]` and the hull it names (`vessels/<name>.toml` beside the scenarios'
//! folder) → [`ahc_heave::VesselSpec`].

use crate::field::positive;
use crate::{ConfigError, FieldError, parse_file, raw};
use ahc_heave::vessel::{Hull, Point, Slew};
use ahc_heave::{JonswapSpec, LeverArm, VesselSpec};
use std::path::{Path, PathBuf};

/// The hull file a scenario's `[vessel] hull = NAME` names: `<scenario folder>/../vessels/NAME.toml`.
pub fn hull_file(scenario: &Path, name: &str) -> PathBuf {
    let folder = scenario.parent().unwrap_or(Path::new("."));
    folder
        .join("..")
        .join("vessels")
        .join(format!("{name}.toml"))
}

/// A file under the vessels folder beside the scenarios' folder, by name (not a path).
fn vessel_file(
    scenario: &Path,
    field: &str,
    name: &str,
    ext: &str,
) -> Result<PathBuf, ConfigError> {
    if name.is_empty() || name.contains(['/', '\\']) || name.contains("..") {
        return Err(FieldError::new(field, "a name under vessels/, not a path").in_file(scenario));
    }
    let folder = scenario.parent().unwrap_or(Path::new("."));
    let file = folder.join("..").join("vessels").join(name);
    Ok(match file.extension() {
        Some(_) => file,
        None => file.with_extension(ext),
    })
}

/// `[vessel] rao`: the table read and checked, its errors naming the file and the line.
fn rao_table(
    scenario: &Path,
    name: &str,
) -> Result<std::sync::Arc<ahc_heave::rao::RaoTable>, ConfigError> {
    let file = vessel_file(scenario, "vessel.rao", name, "csv")?;
    let text = std::fs::read_to_string(&file).map_err(|err| ConfigError::Read {
        file: file.clone(),
        err,
    })?;
    let table = ahc_heave::rao::RaoTable::parse(&text).map_err(|e| ConfigError::Parse {
        file: file.clone(),
        message: e.to_string(),
    })?;
    Ok(std::sync::Arc::new(table))
}

/// The scenario's vessel in its sea, its hull read and checked.
pub(crate) fn load(
    scenario: &Path,
    v: &raw::Vessel,
    sea: JonswapSpec,
) -> Result<VesselSpec, ConfigError> {
    if v.hull.is_empty() || v.hull.contains(['/', '\\']) || v.hull.contains("..") {
        return Err(
            FieldError::new("vessel.hull", "a name under vessels/, not a path").in_file(scenario),
        );
    }
    let file = hull_file(scenario, &v.hull);
    let h: raw::Hull = parse_file(&file)?;
    let hull = Hull {
        length_m: h.length_m,
        beam_m: h.beam_m,
        draught_m: h.draught_m,
        block_coefficient: h.block_coefficient,
        roll_period_s: h.roll_period_s,
        roll_damping_ratio: h.roll_damping_ratio,
    };
    hull.check().map_err(|e| {
        let field = e.field();
        FieldError::new(field.trim_start_matches("vessel."), e.reason()).in_file(&file)
    })?;
    let in_scenario = |e: FieldError| e.in_file(scenario);
    let slews = v
        .slew
        .iter()
        .map(|s| {
            Ok(Slew {
                at_s: s.at_s,
                duration_s: positive("vessel.slew.duration_s", s.duration_s)?,
                to: point(s.to),
            })
        })
        .collect::<Result<Vec<_>, FieldError>>()
        .map_err(in_scenario)?;
    Ok(VesselSpec {
        sea,
        hull,
        speed_m_s: v.speed_m_s,
        wave_heading_deg: v.wave_heading_deg,
        mru: point(v.mru),
        sheave: point(v.sheave),
        slews,
        lever_arm: lever_arm(v.lever_arm.as_deref()).map_err(in_scenario)?,
        rao: v
            .rao
            .as_deref()
            .map(|n| rao_table(scenario, n))
            .transpose()?,
    })
}

fn lever_arm(name: Option<&str>) -> Result<LeverArm, FieldError> {
    let Some(name) = name else {
        return Ok(LeverArm::Receiver);
    };
    LeverArm::ALL
        .into_iter()
        .find(|l| l.name() == name)
        .ok_or_else(|| {
            FieldError::new(
                "vessel.lever_arm",
                format!("{name:?}: one of \"receiver\", \"unit\", \"none\""),
            )
        })
}

fn point([x_m, y_m, z_m]: [f64; 3]) -> Point {
    Point { x_m, y_m, z_m }
}
