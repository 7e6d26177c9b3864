//! CSV of the export: one line per stored realization, one column per axis path (RFC 4180
//! quoting).

use std::fmt::Write as _;

use grainfrac_core::summary::CrackState;

use crate::queue::CRACK_STATES;
use crate::results::ResultRow;

/// Quote a CSV field when it needs it (RFC 4180).
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn csv_value(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::String(s) => csv_field(s),
        serde_json::Value::Null => String::new(),
        other => csv_field(&other.to_string()),
    }
}

fn opt(v: Option<f64>) -> String {
    v.map(|x| x.to_string()).unwrap_or_default()
}

/// Render rows as CSV: one column per axis path after `job,point`.
pub fn to_csv(axes: &[String], rows: &[ResultRow]) -> String {
    let mut out = String::from("job,point");
    for a in axes {
        out.push(',');
        out.push_str(&csv_field(a));
    }
    out.push_str(
        ",seed,realization,attempt,peak_stress_mpa,youngs_modulus_gpa,poisson_ratio,strain_at_peak,\
         crack_initiation_mpa,crack_damage_mpa,\
         intraphase_mode_i,intraphase_mode_ii,intraphase_mixed,\
         homophase_mode_i,homophase_mode_ii,homophase_mixed,\
         interphase_mode_i,interphase_mode_ii,interphase_mixed,cracks_total,\
         wall_s,stopped_because,worker,steps,time_step_s,added_mass_fraction,\
         external_j,strain_j,kinetic_j,damping_j,fracture_j,friction_j,contact_j,\
         energy_balance_error",
    );
    // Appended at the end, so that scripts reading columns by position keep working.
    out.push_str(",crack_initiation_lsr_mpa,crack_initiation_count_mpa");
    for state in CRACK_STATES {
        for col in STATE_COLUMNS {
            let _ = write!(out, ",{state}_{col}");
        }
    }
    out.push_str(
        ",ygeo_mode_i,ygeo_mode_ii,ygeo_mixed,mode_mixity_median,\
         max_balance_error,max_kinetic_ratio_before_peak\n",
    );
    for r in rows {
        let _ = write!(out, "{},{}", r.job, r.point);
        for a in axes {
            out.push(',');
            out.push_str(&csv_value(
                r.params.get(a).unwrap_or(&serde_json::Value::Null),
            ));
        }
        let c = &r.cracks;
        let _ = writeln!(
            out,
            ",{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.seed,
            r.realization,
            r.attempt,
            r.peak_stress_mpa,
            opt(r.youngs_modulus_gpa),
            opt(r.poisson_ratio),
            r.strain_at_peak,
            opt(r.crack_initiation_mpa),
            opt(r.crack_damage_mpa),
            c.intraphase.mode_i,
            c.intraphase.mode_ii,
            c.intraphase.mixed,
            c.homophase.mode_i,
            c.homophase.mode_ii,
            c.homophase.mixed,
            c.interphase.mode_i,
            c.interphase.mode_ii,
            c.interphase.mixed,
            c.total,
            r.wall_s,
            csv_field(&r.stopped_because),
            csv_field(r.worker.as_deref().unwrap_or("")),
            r.steps,
            r.time_step_s,
            r.added_mass_fraction,
            r.energy.external_j,
            r.energy.strain_j,
            r.energy.kinetic_j,
            r.energy.damping_j,
            r.energy.fracture_j,
            r.energy.friction_j,
            r.energy.contact_j,
            r.energy_balance_error,
        );
        // Replace the line end with the appended columns.
        out.pop();
        let _ = write!(
            out,
            ",{},{}",
            opt(r.crack_initiation_lsr_mpa),
            opt(r.crack_initiation_count_mpa)
        );
        for (_, state) in r.crack_states.named() {
            state_cells(&mut out, state);
        }
        let y = r.cracks_ygeo.by_mode();
        let _ = writeln!(
            out,
            ",{},{},{},{},{},{}",
            y.mode_i,
            y.mode_ii,
            y.mixed,
            opt(r
                .mode_mixity_deciles
                .as_ref()
                .and_then(|d| (d.len() == 11).then(|| d[5]))),
            r.max_balance_error,
            r.max_kinetic_ratio_before_peak,
        );
    }
    out
}

/// The columns of each crack state, after `<state>_` (docs/design.md §7).
const STATE_COLUMNS: [&str; 13] = [
    "stress_mpa",
    "axial_strain",
    "joints",
    "intraphase",
    "homophase",
    "interphase",
    "mode_i",
    "mode_ii",
    "mixed",
    "grain_boundary_cracks",
    "intragranular_cracks",
    "intergranular_cracks",
    "transgranular_cracks",
];

/// The [`STATE_COLUMNS`] cells of one state: empty where the state is not defined.
fn state_cells(out: &mut String, state: Option<&CrackState>) {
    let Some(s) = state else {
        out.push_str(&",".repeat(STATE_COLUMNS.len()));
        return;
    };
    let j = s.joints.with_total();
    let modes = j.by_mode();
    let k = &s.kranz;
    let _ = write!(
        out,
        ",{},{},{},{},{},{},{},{},{},{},{},{},{}",
        s.stress_mpa,
        s.axial_strain,
        j.total,
        j.intraphase.total(),
        j.homophase.total(),
        j.interphase.total(),
        modes.mode_i,
        modes.mode_ii,
        modes.mixed,
        k.grain_boundary.cracks,
        k.intragranular.cracks,
        k.intergranular.cracks,
        k.transgranular.cracks,
    );
}
