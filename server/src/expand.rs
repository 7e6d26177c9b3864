//! Sweep expansion: a base scene and its axes become parameter points, each a complete scene
//! validated exactly as the CLI validates a scene file.
//!
//! Axes with explicit `values` or `sampling: grid` are crossed (Cartesian product, first axis
//! slowest). Axes with `random`, `lhs` or `sobol` sampling form one joint design of `samples`
//! points over all of them (they must agree on `samples` and on the sampling kind), which is
//! then crossed with the grid axes. Designs are deterministic from the sweep seed.

use grainfrac_api::{Axis, Sampling};
use grainfrac_core::scene::Scene;
use serde_json::Value;

use crate::error::AppError;
use crate::sampling;

/// Most parameter points one sweep may have.
pub const MAX_POINTS: u64 = 100_000;
/// Most jobs (points × realizations) one sweep may have.
pub const MAX_JOBS: u64 = 2_000_000;

/// One parameter point of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// `{axis path: value}` for every axis, in axis order.
    pub params: Vec<(String, Value)>,
    /// The point's complete scene (defaults filled in; seed and realization set per job).
    pub scene: Value,
}

/// A scene path segment.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Segment {
    Key(String),
    Index(usize),
}

/// Split `phases.0.tensile_strength_mpa` or `phases[0].tensile_strength_mpa` into segments.
fn segments(path: &str) -> Option<Vec<String>> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let (name, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if name.is_empty() && (out.is_empty() || rest.is_empty()) {
            return None;
        }
        if !name.is_empty() {
            out.push(name.to_string());
        }
        while let Some(r) = rest.strip_prefix('[') {
            let end = r.find(']')?;
            out.push(r[..end].to_string());
            rest = &r[end + 1..];
        }
        if !rest.is_empty() {
            return None;
        }
    }
    Some(out)
}

/// Resolve `path` against the full base scene; the error message says what is unknown.
fn resolve(base: &Value, path: &str) -> Result<Vec<Segment>, String> {
    let parts = segments(path).ok_or_else(|| format!("malformed path {path:?}"))?;
    if let Some(first) = parts.first()
        && matches!(first.as_str(), "seed" | "realization" | "version")
        && parts.len() == 1
    {
        return Err(format!(
            "`{first}` cannot be swept: the sweep sets seed and realization itself"
        ));
    }
    let mut node = base;
    let mut walked = String::new();
    let mut out = Vec::new();
    for part in parts {
        let where_ = if walked.is_empty() {
            "the scene".to_string()
        } else {
            format!("`{walked}`")
        };
        match node {
            Value::Object(map) => {
                node = map.get(&part).ok_or_else(|| {
                    format!("unknown path {path:?}: {where_} has no field `{part}`")
                })?;
                out.push(Segment::Key(part.clone()));
            }
            Value::Array(items) => {
                let i: usize = part.parse().map_err(|_| {
                    format!("unknown path {path:?}: {where_} is a list, `{part}` is not an index")
                })?;
                node = items.get(i).ok_or_else(|| {
                    format!(
                        "unknown path {path:?}: {where_} has {} entries, no index {i}",
                        items.len()
                    )
                })?;
                out.push(Segment::Index(i));
            }
            _ => {
                return Err(format!(
                    "unknown path {path:?}: {where_} is a value, it has no field `{part}`"
                ));
            }
        }
        if !walked.is_empty() {
            walked.push('.');
        }
        walked.push_str(&part);
    }
    Ok(out)
}

fn get<'a>(v: &'a Value, path: &[Segment]) -> &'a Value {
    path.iter().fold(v, |node, s| match s {
        Segment::Key(k) => &node[k.as_str()],
        Segment::Index(i) => &node[*i],
    })
}

fn set(v: &mut Value, path: &[Segment], value: Value) {
    let mut node = v;
    for s in path {
        node = match s {
            Segment::Key(k) => &mut node[k.as_str()],
            Segment::Index(i) => &mut node[*i],
        };
    }
    *node = value;
}

/// One axis after checking: its resolved path and how its values arise.
struct Checked {
    path: Vec<Segment>,
    kind: Kind,
}

enum Kind {
    Values(Vec<Value>),
    Joint { min: f64, max: f64 },
}

/// Validate the base scene: the full scene value (every default filled in) or the CLI's error.
pub fn base_scene(scene: &Value) -> Result<Value, AppError> {
    Scene::from_value(scene).map(|s| s.to_value()).map_err(|e| {
        // The scene's own field path, as the CLI names it; the whole scene (not an object)
        // is `scene`.
        let field = if e.field.is_empty() {
            "scene".to_string()
        } else {
            e.field
        };
        AppError::invalid("invalid_scene", field, e.message)
    })
}

/// Check that `value` at `path` makes a valid scene on its own; the scene's message otherwise.
fn try_value(base: &Value, path: &[Segment], value: &Value) -> Result<(), String> {
    let mut scene = base.clone();
    set(&mut scene, path, value.clone());
    Scene::from_value(&scene)
        .map(|_| ())
        .map_err(|e| format!("the scene rejects {value}: {}: {}", e.field, e.message))
}

/// Expand `axes` over the full `base` scene into points. Errors name the axis field.
pub fn expand(base: &Value, axes: &[Axis], seed: u64) -> Result<Vec<Point>, AppError> {
    let mut checked = Vec::with_capacity(axes.len());
    let mut joint: Option<(Sampling, u32, usize)> = None;
    for (i, axis) in axes.iter().enumerate() {
        let f = |name: &str| format!("axes[{i}].{name}");
        let path = resolve(base, &axis.path)
            .map_err(|m| AppError::invalid("unknown_path", f("path"), m))?;
        if axes[..i].iter().any(|a| a.path == axis.path) {
            return Err(AppError::invalid(
                "duplicate_axis",
                f("path"),
                format!("{:?} is already swept by an earlier axis", axis.path),
            ));
        }
        let range = (axis.min, axis.max, axis.samples);
        let kind = match (&axis.values, range) {
            (Some(values), (None, None, None)) if axis.sampling.is_none() => {
                if values.is_empty() {
                    return Err(AppError::invalid(
                        "invalid_axis",
                        f("values"),
                        "needs at least one value",
                    ));
                }
                for (j, v) in values.iter().enumerate() {
                    try_value(base, &path, v).map_err(|m| {
                        AppError::invalid("invalid_value", format!("axes[{i}].values[{j}]"), m)
                    })?;
                }
                Kind::Values(values.clone())
            }
            (Some(_), _) => {
                return Err(AppError::invalid(
                    "invalid_axis",
                    f("values"),
                    "give either `values` or `min`, `max`, `samples` (and `sampling`), not both",
                ));
            }
            (None, (Some(min), Some(max), Some(samples))) => {
                if !(min.is_finite() && max.is_finite() && min <= max) {
                    return Err(AppError::invalid(
                        "invalid_axis",
                        f("max"),
                        format!("need finite min ≤ max, got min {min}, max {max}"),
                    ));
                }
                if samples == 0 {
                    return Err(AppError::invalid(
                        "invalid_axis",
                        f("samples"),
                        "must be at least 1",
                    ));
                }
                if !get(base, &path).is_number() {
                    return Err(AppError::invalid(
                        "invalid_axis",
                        f("path"),
                        format!("{:?} is not a number in the scene; use `values`", axis.path),
                    ));
                }
                for (name, v) in [("min", min), ("max", max)] {
                    try_value(base, &path, &Value::from(v))
                        .map_err(|m| AppError::invalid("invalid_value", f(name), m))?;
                }
                match axis.sampling.unwrap_or(Sampling::Grid) {
                    Sampling::Grid => Kind::Values(
                        sampling::linspace(min, max, samples as usize)
                            .into_iter()
                            .map(Value::from)
                            .collect(),
                    ),
                    s => {
                        match joint {
                            None => joint = Some((s, samples, 1)),
                            Some((s0, _, _)) if s0 != s => {
                                return Err(AppError::invalid(
                                    "invalid_axis",
                                    f("sampling"),
                                    "all random/lhs/sobol axes form one joint design and must use the same sampling",
                                ));
                            }
                            Some((_, n0, _)) if n0 != samples => {
                                return Err(AppError::invalid(
                                    "invalid_axis",
                                    f("samples"),
                                    format!(
                                        "all random/lhs/sobol axes form one joint design of {n0} samples; got {samples}"
                                    ),
                                ));
                            }
                            Some((s0, n0, d)) => joint = Some((s0, n0, d + 1)),
                        }
                        Kind::Joint { min, max }
                    }
                }
            }
            (None, _) => {
                let missing = ["min", "max", "samples"]
                    .into_iter()
                    .zip([range.0.is_none(), range.1.is_none(), range.2.is_none()])
                    .find(|(_, m)| *m)
                    .map(|(n, _)| n)
                    .unwrap_or("values");
                return Err(AppError::invalid(
                    "invalid_axis",
                    f(missing),
                    "an axis needs `values`, or `min`, `max` and `samples`",
                ));
            }
        };
        checked.push(Checked { path, kind });
    }

    // Size of the expansion, before building anything.
    let mut count: u64 = 1;
    for c in &checked {
        if let Kind::Values(v) = &c.kind {
            count = count.saturating_mul(v.len() as u64);
        }
    }
    if let Some((_, n, _)) = joint {
        count = count.saturating_mul(u64::from(n));
    }
    if count > MAX_POINTS {
        return Err(AppError::invalid(
            "too_large",
            "axes",
            format!("the axes expand to {count} points; at most {MAX_POINTS} are allowed"),
        ));
    }

    let design: Vec<Vec<f64>> = match joint {
        None => vec![vec![]],
        Some((s, n, dim)) => {
            let design_seed = seed ^ 0x9e37_79b9_7f4a_7c15;
            match s {
                Sampling::Random => sampling::random(n as usize, dim, design_seed),
                Sampling::Lhs => sampling::latin_hypercube(n as usize, dim, design_seed),
                Sampling::Sobol => {
                    if dim > sampling::SOBOL_MAX_DIM {
                        return Err(AppError::invalid(
                            "invalid_axis",
                            "axes",
                            format!(
                                "sobol sampling supports at most {} axes",
                                sampling::SOBOL_MAX_DIM
                            ),
                        ));
                    }
                    sampling::sobol(n as usize, dim, design_seed)
                }
                // Grid axes are crossed as value lists and never join the design.
                Sampling::Grid => vec![vec![]],
            }
        }
    };

    // Cartesian product of the value axes (first slowest), then the joint design.
    let value_axes: Vec<usize> = (0..checked.len())
        .filter(|&i| matches!(checked[i].kind, Kind::Values(_)))
        .collect();
    let mut combos: Vec<Vec<usize>> = vec![vec![]];
    for &i in &value_axes {
        let Kind::Values(values) = &checked[i].kind else {
            continue;
        };
        combos = combos
            .into_iter()
            .flat_map(|c| {
                (0..values.len()).map(move |j| {
                    let mut c = c.clone();
                    c.push(j);
                    c
                })
            })
            .collect();
    }

    let mut points = Vec::with_capacity(count as usize);
    for combo in &combos {
        for row in &design {
            let mut scene = base.clone();
            let mut params = Vec::with_capacity(checked.len());
            let (mut vi, mut di) = (0, 0);
            for (i, c) in checked.iter().enumerate() {
                let v = match &c.kind {
                    Kind::Values(values) => {
                        vi += 1;
                        values[combo[vi - 1]].clone()
                    }
                    Kind::Joint { min, max } => {
                        di += 1;
                        Value::from(min + (max - min) * row[di - 1])
                    }
                };
                set(&mut scene, &c.path, v.clone());
                params.push((axes[i].path.clone(), v));
            }
            let parsed = Scene::from_value(&scene).map_err(|e| {
                let at: Vec<String> = params.iter().map(|(p, v)| format!("{p} = {v}")).collect();
                AppError::invalid(
                    "invalid_value",
                    "axes",
                    format!(
                        "the point {{{}}} makes an invalid scene: {}: {}",
                        at.join(", "),
                        e.field,
                        e.message
                    ),
                )
            })?;
            points.push(Point {
                params,
                scene: parsed.to_value(),
            });
        }
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn granite() -> Value {
        let text = include_str!("../../scenes/ucs-granite.json");
        base_scene(&serde_json::from_str(text).unwrap()).unwrap()
    }

    fn axis(path: &str) -> Axis {
        Axis {
            path: path.into(),
            values: None,
            min: None,
            max: None,
            samples: None,
            sampling: None,
        }
    }

    fn field(e: AppError) -> String {
        match e {
            AppError::Invalid { field, .. } => field,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn paths_accept_dots_and_brackets() {
        let base = granite();
        assert!(resolve(&base, "phases.0.tensile_strength_mpa").is_ok());
        assert!(resolve(&base, "phases[0].tensile_strength_mpa").is_ok());
        assert!(resolve(&base, "boundaries.interphase.tensile_strength_mpa").is_ok());
        assert!(resolve(&base, "boundaries.interphase.strength").is_err());
        assert!(resolve(&base, "phases.99.tensile_strength_mpa").is_err());
        assert!(resolve(&base, "seed").is_err());
        assert!(resolve(&base, "").is_err());
    }

    #[test]
    fn grid_crosses_values_and_sets_them() {
        let base = granite();
        let mut a = axis("boundaries.interphase.tensile_strength_mpa");
        a.values = Some(vec![4.into(), 6.into()]);
        let mut b = axis("phases.0.cohesion_mpa");
        (b.min, b.max, b.samples) = (Some(30.0), Some(50.0), Some(3));
        let pts = expand(&base, &[a, b], 1).unwrap();
        assert_eq!(pts.len(), 6);
        assert_eq!(
            pts[4].scene["boundaries"]["interphase"]["tensile_strength_mpa"],
            6.0
        );
        assert_eq!(pts[4].scene["phases"][0]["cohesion_mpa"], 40.0);
        assert_eq!(
            pts[4].params[1],
            ("phases.0.cohesion_mpa".to_string(), Value::from(40.0))
        );
    }

    #[test]
    fn joint_designs_stay_in_range_and_are_deterministic() {
        let base = granite();
        let mut a = axis("boundaries.interphase.tensile_strength_mpa");
        (a.min, a.max, a.samples, a.sampling) =
            (Some(2.0), Some(10.0), Some(16), Some(Sampling::Sobol));
        let mut b = axis("boundaries.homophase.tensile_strength_mpa");
        (b.min, b.max, b.samples, b.sampling) =
            (Some(3.0), Some(9.0), Some(16), Some(Sampling::Sobol));
        let pts = expand(&base, &[a.clone(), b.clone()], 7).unwrap();
        assert_eq!(pts.len(), 16);
        for p in &pts {
            let x = p.params[0].1.as_f64().unwrap();
            assert!((2.0..=10.0).contains(&x));
        }
        assert_eq!(pts, expand(&base, &[a.clone(), b.clone()], 7).unwrap());
        b.samples = Some(8);
        assert_eq!(
            field(expand(&base, &[a, b], 7).unwrap_err()),
            "axes[1].samples"
        );
    }

    #[test]
    fn bad_axes_name_their_field() {
        let base = granite();
        let mut a = axis("boundaries.interphase.tensile_strength_mpa");
        a.values = Some(vec![5.into(), (-1).into()]);
        assert_eq!(
            field(expand(&base, &[a], 1).unwrap_err()),
            "axes[0].values[1]"
        );
        let mut b = axis("boundaries.nope");
        b.values = Some(vec![1.into()]);
        assert_eq!(field(expand(&base, &[b], 1).unwrap_err()), "axes[0].path");
        let mut c = axis("phases.0.cohesion_mpa");
        (c.min, c.max, c.samples) = (Some(-5.0), Some(5.0), Some(2));
        assert_eq!(field(expand(&base, &[c], 1).unwrap_err()), "axes[0].min");
    }
}
