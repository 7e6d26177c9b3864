//! `grainfrac-worker mesh SCENE.json --out DIR`: grains and mesh only (docs/design.md §2).
//!
//! Writes `DIR/mesh.json` (the [`MeshReport`](grainfrac_core::mesh::MeshReport)) and
//! `DIR/specimen.svg`. A rejected scene writes nothing, not even DIR.

use std::fs;

use grainfrac_core::Scene;
use grainfrac_core::mesh::mesh_scene;
use grainfrac_core::output::svg::SvgScene;

use crate::CliError;
use crate::cli::MeshArgs;

/// Run `mesh`.
pub fn run(args: &MeshArgs) -> Result<(), CliError> {
    let text = fs::read_to_string(&args.scene).map_err(|e| {
        CliError::BadInput(format!(
            "{}: cannot read the scene: {e}",
            args.scene.display()
        ))
    })?;
    let scene = Scene::from_json_str(&text)?;
    let meshed = mesh_scene(&scene)?;
    let names: Vec<String> = scene.phases.iter().map(|p| p.name.clone()).collect();
    let svg = SvgScene::new(&meshed, &names)
        .with_title(format!(
            "{}, {} triangles (seed {}, realization {})",
            match meshed.report.grains {
                0 => "conventional FDEM (no grains)".to_string(),
                n => format!("{n} grains"),
            },
            meshed.report.triangles,
            scene.seed,
            scene.realization
        ))
        .render();
    let failed = |what: &str, e: std::io::Error| CliError::Failed(format!("{what}: {e}"));
    fs::create_dir_all(&args.out).map_err(|e| failed(&args.out.display().to_string(), e))?;
    let json = args.out.join("mesh.json");
    fs::write(&json, meshed.report.to_json_pretty() + "\n")
        .map_err(|e| failed(&json.display().to_string(), e))?;
    let svg_path = args.out.join("specimen.svg");
    fs::write(&svg_path, svg).map_err(|e| failed(&svg_path.display().to_string(), e))?;
    let r = &meshed.report;
    println!(
        "mesh: {} grains, {} triangles, {} cohesive elements, min angle {:.1}°, p05 {:.1}°, {:.3} s → {}",
        r.grains,
        r.triangles,
        r.cohesive_elements,
        r.min_angle_deg,
        r.p05_angle_deg,
        r.wall_s,
        args.out.display()
    );
    Ok(())
}
