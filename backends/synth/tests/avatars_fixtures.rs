//! The committed avatar fixtures (`fixtures/avatars/{actor-neutral,child,robot}/`) load with vfa-geometry's
//! loader with their texture and UVs, have the documented counts and pieces, and are exactly what
//! `vfa_synth::avatars` generates (so `make_avatars` reproduces them byte for byte).

#![allow(clippy::unwrap_used)] // tests may abort on unexpected failures

use std::path::{Path, PathBuf};

use vfa_geometry::io::{load_avatar, LoadOptions};
use vfa_geometry::AvatarMesh;
use vfa_synth::avatars::{self, GeneratedAvatar};
use vfa_synth::canonical::load_canonical_face;

fn fixture(name: &str) -> PathBuf {
    Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/avatars"
    ))
    .join(name)
}

fn load(name: &str) -> AvatarMesh {
    load_avatar(
        &fixture(&format!("{name}/{name}.obj")),
        &LoadOptions::default(),
    )
    .unwrap()
}

/// Counts, pieces, texture and UVs of a loaded fixture.
fn check_loaded(a: &AvatarMesh, source_vertices: usize, triangles: usize, components: &[usize]) {
    let report = a.report();
    assert_eq!(a.source.vertex_count(), source_vertices);
    assert_eq!(a.render_triangles.len(), triangles);
    assert_eq!(report.component_vertex_counts, components);
    assert_eq!(report.non_manifold_edges, 0);
    assert_eq!(report.unreferenced_vertices, 0);
    assert_eq!(report.out_of_range_triangles, 0);
    let texture = a
        .base_color
        .as_ref()
        .expect("the MTL's map_Kd texture loads");
    assert_eq!((texture.width, texture.height), (512, 512));
    assert_eq!(a.render_uvs.len(), a.render_vertex_count());
    assert!(a
        .render_uvs
        .iter()
        .all(|uv| (0.0..=1.0).contains(&uv.x) && (0.0..=1.0).contains(&uv.y)));
}

/// Regenerates `avatar` into a temporary folder and compares every file with the committed one.
fn check_regenerates(avatar: &GeneratedAvatar) {
    let dir = tempfile::tempdir().unwrap();
    let paths = avatar.write(dir.path()).unwrap();
    for path in [&paths.obj, &paths.mtl, &paths.png] {
        let file = path.file_name().unwrap().to_str().unwrap();
        let committed = std::fs::read(fixture(&format!("{}/{file}", avatar.name))).unwrap();
        let fresh = std::fs::read(path).unwrap();
        assert!(
            committed == fresh,
            "{file}: the committed fixture differs from the generator's output; rerun \
             `cargo run -p vfa-synth --release --example make_avatars -- fixtures/avatars`"
        );
    }
}

#[test]
fn actor_neutral_fixture_is_the_actor_mesh_with_its_parts() {
    let a = load("actor-neutral");
    // Head surface (face + skull + mouth cavity + sockets welded), two eyeballs, neck, two ears.
    check_loaded(&a, 2174, 4324, &[1048, 362, 362, 146, 128, 128]);
    // An adult head with neck, in metres: 0.2–0.4 m tall, 0.12–0.2 m wide.
    let size = a.bounding_box().size();
    assert!(
        size.y > 0.2 && size.y < 0.4 && size.x > 0.12 && size.x < 0.2,
        "{size}"
    );
}

#[test]
fn child_fixture_is_one_closed_head_of_another_topology() {
    let a = load("child");
    // Cube sphere of 22 quads per face edge: 6·22² + 2 vertices, 12·22² triangles.
    check_loaded(&a, 6 * 22 * 22 + 2, 12 * 22 * 22, &[6 * 22 * 22 + 2]);
    let report = a.report();
    assert_eq!(report.boundary_edges, 0);
    assert_eq!(report.degenerate_triangles, 0);
    // Base ellipsoid 2·0.083 m tall, plus the hair volume on top (≤ 7 mm) and the chin (≤ 3 mm).
    let size = a.bounding_box().size();
    assert!(size.y > 0.166 && size.y < 0.166 + 0.011, "{size}");
}

#[test]
fn robot_fixture_has_head_antenna_and_bolts_and_a_matching_controller_file() {
    let a = load("robot");
    // Cube sphere 18: 6·18² + 2 = 1946; a 12-sided capped stalk 26, a 8×16 ball 7·16 + 2 = 114, two
    // 20-sided bolts 42 each.
    check_loaded(&a, 2170, 4320, &[1946, 114, 42, 42, 26]);
    let text = std::fs::read_to_string(fixture("robot/robot.controllers.json")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(json["format"], "vfad-controllers");
    assert_eq!(json["source_vertex_count"], 2170);
    let controllers = json["controllers"].as_array().unwrap();
    assert_eq!(controllers.len(), 120);
    assert!(controllers
        .iter()
        .all(|c| c["vertex"].as_u64().unwrap() < 2170));
}

#[test]
fn procedural_fixtures_are_what_the_generator_writes() {
    let child = avatars::child();
    assert_eq!(child, avatars::child());
    check_regenerates(&child);
    check_regenerates(&avatars::robot());
}

#[test]
fn actor_fixture_is_what_the_generator_writes() {
    let dir = std::env::var_os("VFAD_MODELS_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(std::env::var_os("HOME").unwrap_or_default()).join(".cache/vfad/models")
        });
    let path = dir.join("geometry_pipeline_metadata_landmarks.binarypb");
    if !path.exists() {
        eprintln!(
            "skipping: {} not installed (scripts/setup-models)",
            path.display()
        );
        return;
    }
    let face = load_canonical_face(&path).unwrap();
    check_regenerates(&avatars::actor_neutral(&face));
}
