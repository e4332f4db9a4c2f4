//! Loading the real avatar files in ../shared/data: the MediaPipe canonical face (OBJ), its iris
//! variant, and Suzanne (glTF with external buffer and textures).
#![allow(clippy::unwrap_used)] // tests may abort on unexpected failures

use std::path::Path;

use glam::Vec3;
use vfa_geometry::io::{load_avatar, load_gltf, load_obj, write_gltf_take, write_obj, LoadOptions};

use vfa_backend::testing::shared_data;

const FACE: &str = "avatars/mediapipe-canonical-face/canonical_face_model.obj";
const IRIS: &str = "avatars/mediapipe-canonical-face/face_model_with_iris.obj";
const SUZANNE: &str = "avatars/suzanne/glTF/Suzanne.gltf";

/// The `v` lines parsed independently of the loader.
fn v_lines(path: &Path) -> Vec<Vec3> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter_map(|l| l.strip_prefix("v "))
        .map(|l| {
            let f: Vec<f32> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            Vec3::new(f[0], f[1], f[2])
        })
        .collect()
}

#[test]
fn canonical_face_shared_data_keeps_landmark_identity() {
    let Some(path) = shared_data(FACE) else {
        return;
    };
    let a = load_obj(&path, &LoadOptions::default()).unwrap();
    assert_eq!(a.source.vertex_count(), 468);
    assert_eq!(
        a.source.positions,
        v_lines(&path),
        "source vertex i must be OBJ vertex i"
    );
    assert_eq!(a.source.positions[4], Vec3::new(0.0, -0.46317, 7.58658));
    assert!((a.source.positions[4].z - 7.587).abs() < 5e-4);
    // The most forward vertex is landmark 4 (the nose tip).
    let front = (0..468)
        .max_by(|&i, &j| a.source.positions[i].z.total_cmp(&a.source.positions[j].z))
        .unwrap();
    assert_eq!(front, 4);
    assert_eq!(a.source.triangles.len(), 898);
    // Every vertex has exactly one vt, so no seam copies.
    assert_eq!(a.render_vertex_count(), 468);
    let mut seen = vec![false; 468];
    for &s in &a.render_to_source {
        assert!(!seen[s as usize]);
        seen[s as usize] = true;
    }
    // First face "f 174/43 156/119 134/220": render corner 0 is v 174 (source 173) with vt 43 flipped.
    assert_eq!(a.source.triangles[0], [173, 155, 133]);
    let text = std::fs::read_to_string(&path).unwrap();
    let vt43: Vec<f32> = text
        .lines()
        .filter_map(|l| l.strip_prefix("vt "))
        .nth(42)
        .unwrap()
        .split_whitespace()
        .map(|x| x.parse().unwrap())
        .collect();
    let r = a.render_triangles[0][0] as usize;
    assert_eq!(a.render_to_source[r], 173);
    assert!(
        (a.render_uvs[r].x - vt43[0]).abs() < 1e-6
            && (a.render_uvs[r].y - (1.0 - vt43[1])).abs() < 1e-6,
        "{} vs {vt43:?}",
        a.render_uvs[r]
    );
    let report = a.report();
    assert_eq!(report.component_vertex_counts, vec![468]);
    assert_eq!(report.edge_count, 1365);
    assert_eq!(report.boundary_edges, 36);
    assert_eq!(report.boundary_loops, 1);
    assert_eq!(report.non_manifold_edges, 0);
    assert_eq!(report.unreferenced_vertices, 0);
    // 0.906 cm is the mean over distinct edges; `mean_edge_length` counts interior edges twice.
    eprintln!(
        "canonical face mean edge length (per triangle side) {}",
        a.source.mean_edge_length()
    );
    assert!((a.source.mean_edge_length() - 0.906).abs() < 0.05);
    let b = a.bounding_box();
    assert!(
        (b.max.z - 7.587).abs() < 1e-3
            && (b.min.z + 2.436).abs() < 1e-3
            && (b.max.x - 7.743).abs() < 1e-3
    );
}

#[test]
fn iris_face_shared_data_reports_three_components() {
    let Some(path) = shared_data(IRIS) else {
        return;
    };
    let a = load_avatar(&path, &LoadOptions::default()).unwrap();
    assert_eq!(a.source.vertex_count(), 478);
    assert_eq!(a.source.triangles.len(), 906);
    let report = a.report();
    assert_eq!(report.component_count(), 3);
    assert_eq!(report.component_vertex_counts, vec![468, 5, 5]);
    assert_eq!(report.non_manifold_edges, 0);
}

#[test]
fn suzanne_shared_data_welds_to_2012_source_vertices() {
    let Some(path) = shared_data(SUZANNE) else {
        return;
    };
    let a = load_gltf(&path, &LoadOptions::default()).unwrap();
    assert_eq!(a.render_vertex_count(), 11_808);
    assert_eq!(a.render_triangles.len(), 3_936);
    assert_eq!(a.source.vertex_count(), 2_012);
    let report = a.report();
    assert_eq!(report.component_vertex_counts, vec![1_754, 129, 129]);
    assert_eq!(report.edge_count, 5_946);
    assert_eq!(report.boundary_edges, 84);
    assert_eq!(report.non_manifold_edges, 0);
    assert_eq!(report.degenerate_triangles, 0);
    assert_eq!(report.unreferenced_vertices, 0);
    eprintln!("Suzanne report: {report:?}");
    let tex = a.base_color.as_ref().unwrap();
    assert_eq!((tex.width, tex.height), (1024, 1024));
    assert_eq!(a.render_uvs.len(), 11_808);
    // Welding is exact for Suzanne: the same count with zero tolerance.
    let exact = LoadOptions {
        weld: vfa_geometry::WeldOptions {
            relative_tolerance: 0.0,
        },
        load_texture: false,
    };
    assert_eq!(
        load_gltf(&path, &exact).unwrap().source.vertex_count(),
        2_012
    );
    // Render copies sit exactly at their source vertex.
    for (r, &s) in a.render_to_source.iter().enumerate() {
        assert_eq!(a.render_positions[r], a.source.positions[s as usize]);
    }
    let b = a.bounding_box();
    assert!(
        (b.max.x - 1.336914).abs() < 1e-5
            && (b.min.y + 0.974609).abs() < 1e-5
            && (b.max.z - 0.825684).abs() < 1e-5
    );
    assert!((a.source.mean_edge_length() - 0.0750).abs() < 0.001);
}

#[test]
fn canonical_face_shared_data_obj_round_trip_and_take() {
    let Some(path) = shared_data(FACE) else {
        return;
    };
    let a = load_obj(&path, &LoadOptions::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    // Open the mouth a little: move the lower half down, proportional to depth below the nose.
    let frames: Vec<Vec<Vec3>> = (0..4)
        .map(|k| {
            a.source
                .positions
                .iter()
                .map(|&p| p - Vec3::Y * (0.05 * k as f32 * (-p.y).max(0.0)))
                .collect()
        })
        .collect();
    let out = dir.path().join("face.obj");
    write_obj(&out, &frames[3], &a).unwrap();
    let b = load_obj(&out, &LoadOptions::default()).unwrap();
    assert_eq!(b.source.positions, frames[3]);
    assert_eq!(b.source.triangles, a.source.triangles);
    let take = dir.path().join("face_take.glb");
    write_gltf_take(&take, &a, &frames, 30.0).unwrap();
    let (doc, buffers, _) = gltf::import(&take).unwrap();
    let prim = doc.meshes().next().unwrap().primitives().next().unwrap();
    assert_eq!(prim.morph_targets().count(), 4);
    let reader = prim.reader(|buf| Some(&buffers[buf.index()].0[..]));
    let rest: Vec<Vec3> = reader.read_positions().unwrap().map(Vec3::from).collect();
    let (last, _, _) = reader.read_morph_targets().nth(3).unwrap();
    for (r, d) in last.unwrap().map(Vec3::from).enumerate() {
        assert!((rest[r] + d - frames[3][a.render_to_source[r] as usize]).length() < 1e-5);
    }
}
