//! `plant.toml` → [`Plant`].

use crate::{ConfigError, FieldError, parse_file, raw};
use ahc_plant::{Plant, PlantParams, Rope, Seabed, Subsea, ValveModel, Water};
use std::path::Path;

/// Loads and validates a plant file.
pub fn load_plant(file: &Path) -> Result<Plant, ConfigError> {
    let r: raw::Plant = parse_file(file)?;
    Plant::try_from(r).map_err(|e| e.in_file(file))
}

/// Loads a plant file with a scenario's `[plant]` keys laid over it, table by table (`None`:
/// [`load_plant`]). An error names the plant file and says the scenario's keys were in it.
pub fn load_plant_over(file: &Path, over: Option<&toml::Table>) -> Result<Plant, ConfigError> {
    let Some(over) = over else {
        return load_plant(file);
    };
    let mut table: toml::Table = parse_file(file)?;
    crate::overlay(&mut table, over.clone());
    let in_file = |message: String| ConfigError::Parse {
        file: file.to_path_buf(),
        message: format!("{message} (with the scenario's [plant] laid over it)"),
    };
    let r: raw::Plant = toml::Value::Table(table)
        .try_into()
        .map_err(|e: toml::de::Error| in_file(e.to_string().trim_end().to_string()))?;
    Plant::try_from(r).map_err(|e| in_file(e.to_string()))
}

impl TryFrom<raw::Valve> for ValveModel {
    type Error = FieldError;
    fn try_from(v: raw::Valve) -> Result<Self, FieldError> {
        let required = |key| FieldError::new(key, "required for model = \"second-order\"");
        Ok(match v.model {
            raw::ValveKind::Proportional => ValveModel::Proportional,
            raw::ValveKind::SecondOrder => ValveModel::SecondOrder {
                omega_n: v.omega_n.ok_or_else(|| required("valve.omega_n"))?,
                zeta: v.zeta.ok_or_else(|| required("valve.zeta"))?,
            },
        })
    }
}

impl TryFrom<raw::Plant> for Plant {
    type Error = FieldError;
    fn try_from(r: raw::Plant) -> Result<Self, FieldError> {
        let table2 = PlantParams::table2();
        let params = PlantParams {
            d_max_m3_per_rev: r.d_max,
            n_max_rpm: r.n_max,
            gear_ratio: r.i_jt,
            drum_radius_m: r.r,
            p_s_pa: r.p_s,
            j_er_kg_m2: r.j_er,
            b_er: r.b_er,
            a_g_m2: r.a_g,
            x_gmax_m: r.x_gmax,
            m_g_kg: r.m_g,
            b_g_n_s_per_m: r.b_g,
            k_g_n_per_m: r.k_g,
            f_fg_n: r.f_fg,
            v_t_m3: r.v_t,
            beta_e_pa: r.beta_e,
            c_t: r.c_t,
            k_v: r.k_v,
            i_max_a: r.i_max,
            valve: ValveModel::try_from(r.valve)?,
            m_eq_kg: r.m_eq,
            k_l_n_per_m: r.k_l,
            c_l_n_s_per_m: r.c_l,
            rope_length_m: r.rope_length,
            g_m_s2: r.g,
            brake_delay_s: r.brake_delay.unwrap_or(table2.brake_delay_s),
            brake_torque_nm: r.brake_torque.unwrap_or(table2.brake_torque_nm),
            tension_min_n: r.t_min.unwrap_or(0.1 * r.m_eq * r.g),
            tension_max_n: r.t_max.unwrap_or(table2.tension_max_n),
            window_m: r.window.unwrap_or(table2.window_m),
            subsea: Subsea {
                rope: r.rope.map(|r| Rope {
                    ea_n: r.ea,
                    damping_ratio: r.damping_ratio,
                    mass_kg_per_m: r.mass_per_m,
                    weight_n_per_m: r.weight_per_m,
                    on_drum_m: r.on_drum,
                }),
                water: r.water.map(|w| Water {
                    rho_kg_m3: w.rho,
                    volume_m3: w.volume,
                    added_mass_coeff: w.added_mass,
                    drag_coeff: w.drag,
                    area_m2: w.area,
                }),
                seabed: r.seabed.map(|b| Seabed {
                    depth_m: b.depth,
                    stiffness_n_per_m: b.stiffness,
                    damping_n_s_per_m: b.damping,
                }),
            },
        };
        Ok(Plant::new(params)?)
    }
}
