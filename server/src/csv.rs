//! CSV of the export: one line per stored realization, one column per axis path (RFC 4180
//! quoting).

use std::fmt::Write as _;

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
         energy_balance_error\n",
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
            r.youngs_modulus_gpa,
            r.poisson_ratio,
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
    }
    out
}
