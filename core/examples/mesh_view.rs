//! Write a large specimen.svg with every element edge drawn, to inspect a mesh by eye:
//! `cargo run -p grainfrac-core --example mesh_view -- SCENE.json OUT.svg [WIDTH_PX]`.

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let [_, scene, out, rest @ ..] = args.as_slice() else {
        eprintln!("usage: mesh_view SCENE.json OUT.svg [WIDTH_PX]");
        std::process::exit(2);
    };
    let width: f64 = rest.first().and_then(|w| w.parse().ok()).unwrap_or(2400.0);
    let text = std::fs::read_to_string(scene).expect("readable scene");
    let scene = grainfrac_core::Scene::from_json_str(&text).unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(2);
    });
    let m = grainfrac_core::mesh::mesh_scene(&scene).expect("meshable scene");
    let names: Vec<String> = scene.phases.iter().map(|p| p.name.clone()).collect();
    let svg = grainfrac_core::output::svg::SvgScene::new(&m, &names)
        .with_width_px(width)
        .with_element_edges(true)
        .render();
    std::fs::write(out, svg).expect("writable output");
}
