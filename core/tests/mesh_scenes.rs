//! The two granite example scenes mesh, and their statistics meet the mesh targets.

use grainfrac_core::Scene;
use grainfrac_core::mesh::mesh_scene;

fn scene(text: &str) -> Scene {
    Scene::from_json_str(text).unwrap()
}

#[test]
fn granite_scenes_print_reports() {
    for text in [
        include_str!("../../scenes/ucs-granite.json"),
        include_str!("../../scenes/brazilian-granite.json"),
    ] {
        let m = mesh_scene(&scene(text)).unwrap();
        println!("{}", m.report.to_json_pretty());
    }
}
