//! Heat-method geodesics against exact distances: great circles on a unit icosphere, Euclidean distance
//! on a plane, the way around a slit, unreached components, and the real MediaPipe face with its mouth
//! cut open. Errors are relative, over vertices farther than 3·h from the source (the heat method smooths
//! the cone tip at the source over a few edges, where relative error is meaningless).
#![allow(clippy::unwrap_used)]

#[path = "geodesic_fixtures.rs"]
mod fixtures;

use fixtures::{great_circle, icosphere, plane};
use glam::Vec3;
use vfa_geometry::geodesic::{HeatBoundary, HeatGeodesics, HeatParams};
use vfa_geometry::TriMesh;

/// Mean and max relative error of `d` against `exact`, over vertices with `exact > exclude`.
fn relative_error(d: &[f64], exact: &[f64], exclude: f64) -> (f64, f64) {
    let mut sum = 0.0;
    let mut max = 0.0f64;
    let mut n = 0usize;
    for (&d, &e) in d.iter().zip(exact) {
        if e > exclude {
            let r = (d - e).abs() / e;
            sum += r;
            max = max.max(r);
            n += 1;
        }
    }
    assert!(n > 0);
    (sum / n as f64, max)
}

fn params(time_factor: f64, boundary: HeatBoundary) -> HeatParams {
    HeatParams { time_factor, boundary, ..HeatParams::default() }
}

fn sphere_error(mesh: &TriMesh, p: HeatParams) -> (f64, f64) {
    let geo = HeatGeodesics::new(mesh, p).unwrap();
    let d = geo.distances_from(&[0]).unwrap();
    let exact: Vec<f64> = mesh.positions.iter().map(|&q| great_circle(mesh.positions[0], q)).collect();
    relative_error(&d, &exact, 3.0 * f64::from(mesh.mean_edge_length()))
}

fn plane_error(mesh: &TriMesh, source: u32, p: HeatParams) -> (f64, f64) {
    let geo = HeatGeodesics::new(mesh, p).unwrap();
    let d = geo.distances_from(&[source]).unwrap();
    let s = mesh.positions[source as usize].as_dvec3();
    let exact: Vec<f64> = mesh.positions.iter().map(|q| q.as_dvec3().distance(s)).collect();
    relative_error(&d, &exact, 3.0 * f64::from(mesh.mean_edge_length()))
}

#[test]
fn icosphere_matches_great_circle_distance() {
    let mesh = icosphere(32);
    assert_eq!(mesh.positions.len(), 10_242);
    let (mean, max) = sphere_error(&mesh, HeatParams::default());
    println!("icosphere 10242 v, m = 5: mean {:.3} %, max {:.3} %", 100.0 * mean, 100.0 * max);
    assert!(mean < 0.02 && max < 0.06, "mean {mean} max {max}");
}

#[test]
fn jittered_plane_matches_euclidean_distance() {
    let mesh = plane(100, 0.3);
    let centre = 50 * 101 + 50;
    let near_edge = 50 * 101 + 5; // 0.05 from the x = 0 boundary
    for (name, source) in [("centre", centre), ("near edge", near_edge)] {
        let (mean, max) = plane_error(&mesh, source, HeatParams::default());
        println!("plane 101² jitter 0.3, source {name}, m = 5 averaged: mean {:.3} %, max {:.3} %", 100.0 * mean, 100.0 * max);
        assert!(mean < 0.02 && max < 0.08, "{name}: mean {mean} max {max}");
    }
}

/// Sweeps m and the boundary condition; prints the table that chose the defaults and asserts the
/// properties that justified them.
#[test]
fn time_factor_and_boundary_sweep() {
    let sphere = icosphere(32);
    let flat = plane(100, 0.3);
    let near_edge = 50 * 101 + 5;
    let corner_ish = 10 * 101 + 10;
    let mut table = Vec::new();
    for m in [1.0, 2.0, 5.0, 10.0] {
        let s = sphere_error(&sphere, params(m, HeatBoundary::Neumann));
        let mut row = vec![s];
        for b in [HeatBoundary::Neumann, HeatBoundary::Dirichlet, HeatBoundary::Averaged] {
            row.push(plane_error(&flat, near_edge, params(m, b)));
            row.push(plane_error(&flat, corner_ish, params(m, b)));
        }
        println!(
            "m = {m:>4}: sphere {:.2}/{:.2} % | plane near-edge/corner source, mean/max %: Neumann {:.2}/{:.2}, {:.2}/{:.2}; \
             Dirichlet {:.2}/{:.2}, {:.2}/{:.2}; averaged {:.2}/{:.2}, {:.2}/{:.2}",
            100.0 * row[0].0, 100.0 * row[0].1,
            100.0 * row[1].0, 100.0 * row[1].1, 100.0 * row[2].0, 100.0 * row[2].1,
            100.0 * row[3].0, 100.0 * row[3].1, 100.0 * row[4].0, 100.0 * row[4].1,
            100.0 * row[5].0, 100.0 * row[5].1, 100.0 * row[6].0, 100.0 * row[6].1,
        );
        table.push(row);
    }
    // m = 5 (index 2) is within 2 % mean everywhere with every boundary condition's average.
    let m5 = &table[2];
    assert!(m5[0].0 < 0.02 && m5[5].0 < 0.02 && m5[6].0 < 0.02, "{m5:?}");
    // Averaging Neumann and Dirichlet beats Neumann alone for sources near the boundary.
    assert!(m5[5].0 < m5[1].0 && m5[6].0 < m5[2].0, "{m5:?}");
}

/// An 80 × 80 grid on [0, 1]² with a slit along x = 0.5 from y = 0 to the tip at y = 0.6 (the slit's
/// vertices are duplicated, so its two sides share no edge); `(mesh, original → duplicate)`.
fn slit_plane() -> (TriMesh, std::collections::HashMap<u32, u32>) {
    let cells = 80u32;
    let mut mesh = plane(cells, 0.0);
    let (slit_i, tip_j) = (40u32, 48u32);
    let mut duplicate = std::collections::HashMap::new();
    for j in 0..tip_j {
        let v = j * (cells + 1) + slit_i;
        mesh.positions.push(mesh.positions[v as usize]);
        duplicate.insert(v, (mesh.positions.len() - 1) as u32);
    }
    // Triangles right of the slit use the duplicates.
    for t in &mut mesh.triangles {
        if t.iter().any(|&v| v % (cells + 1) > slit_i) {
            for v in t.iter_mut() {
                if let Some(&d) = duplicate.get(v) {
                    *v = d;
                }
            }
        }
    }
    (mesh, duplicate)
}

/// The heat method overestimates near the slit: the Neumann heat gradient is tangent to the slit faces
/// (an image source behind the wall), which bends X there. The bias is O(√t): measured 5.5 % at m = 5
/// and 1.3 % at m = 1 on this 80² grid, 9.5 % / 2.8 % on a 40² grid (averaging with Dirichlet barely helps).
#[test]
fn distance_across_a_slit_goes_around_its_end() {
    let (mesh, duplicate) = slit_plane();
    let id = |i: u32, j: u32| j * 81 + i;
    let (a, b) = (id(36, 16), id(44, 16)); // (0.45, 0.2) and (0.55, 0.2)
    let straight = f64::from(mesh.positions[a as usize].distance(mesh.positions[b as usize]));
    let around = 2.0 * (0.05f64.powi(2) + 0.4f64.powi(2)).sqrt();
    let on_slit = id(40, 8); // (0.5, 0.1) and its duplicate: 0 apart in space, 2·(0.6 − 0.1) on the surface
    for (m, tolerance) in [(5.0, 0.08), (1.0, 0.03)] {
        let geo = HeatGeodesics::new(&mesh, params(m, HeatBoundary::Averaged)).unwrap();
        assert_eq!(geo.component_count(), 1);
        let d = geo.distances_from(&[a]).unwrap()[b as usize];
        let sides = geo.distances_from(&[on_slit]).unwrap()[duplicate[&on_slit] as usize];
        println!(
            "slit, m = {m}: across heat {d:.4} vs around the tip {around:.4} (straight {straight:.4}); \
             slit sides heat {sides:.4} vs 1.0"
        );
        assert!((d - around).abs() / around < tolerance, "m = {m}: heat {d} vs around {around}");
        assert!((sides - 1.0).abs() < tolerance, "m = {m}: heat {sides} vs around 1.0");
    }
}

#[test]
fn unreached_component_is_infinite_and_reached_one_is_unchanged() {
    let single = plane(30, 0.2);
    let mut double = single.clone();
    let n = single.positions.len() as u32;
    double.positions.extend(single.positions.iter().map(|p| *p + Vec3::new(0.2, 0.0, 0.5)));
    double.triangles.extend(single.triangles.iter().map(|t| t.map(|v| v + n)));
    let one = HeatGeodesics::new(&single, HeatParams::default()).unwrap().distances_from(&[100]).unwrap();
    let geo = HeatGeodesics::new(&double, HeatParams::default()).unwrap();
    assert_eq!(geo.component_count(), 2);
    let two = geo.distances_from(&[100]).unwrap();
    assert!(two[n as usize..].iter().all(|d| d.is_infinite()));
    for (a, b) in one.iter().zip(&two) {
        assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    }
    // One source in each component: both finite, each component's field is its own.
    let both = geo.distances_from(&[100, n + 300]).unwrap();
    assert!(both.iter().all(|d| d.is_finite()));
    assert!((both[100]).abs() < 1e-12 && both[(n + 300) as usize].abs() < 1e-12);
    for (a, b) in one.iter().zip(&both) {
        assert!((a - b).abs() < 1e-9);
    }
}

#[test]
fn per_source_fields_match_single_queries_and_are_nearly_symmetric() {
    let mesh = icosphere(12);
    let geo = HeatGeodesics::new(&mesh, HeatParams::default()).unwrap();
    let sources: Vec<u32> = (0..40).map(|k| k * 31 % mesh.positions.len() as u32).collect();
    let each = geo.distances_from_each(&sources).unwrap();
    assert_eq!(each.len(), sources.len());
    for (k, &s) in sources.iter().enumerate() {
        let single = geo.distances_from(&[s]).unwrap();
        for (a, b) in single.iter().zip(&each[k]) {
            assert!((a - b).abs() < 1e-9);
        }
    }
    let mut worst = 0.0f64;
    for i in 0..sources.len() {
        for j in 0..sources.len() {
            let (dij, dji) = (each[i][sources[j] as usize], each[j][sources[i] as usize]);
            if dij > 0.3 {
                worst = worst.max((dij - dji).abs() / dij);
            }
        }
    }
    println!("icosphere 1442 v: worst asymmetry |d(a,b) − d(b,a)|/d = {:.3} %", 100.0 * worst);
    assert!(worst < 0.03, "{worst}");
}

/// Several sources at once give the distance to the nearest one, except that the heat method smooths
/// the ridge where fronts meet over ~√t, and each source's region then carries a small offset: measured
/// max abs error 0.26 / 0.11 / 0.08 on radius-1 icospheres of 1 442 / 5 762 / 23 042 vertices at m = 5
/// (0.14 / 0.05 / 0.03 at m = 1); mean relative error 3.7 % on 5 762 vertices at m = 5.
#[test]
fn multi_source_distance_is_distance_to_the_nearest_source() {
    let mesh = icosphere(24);
    let geo = HeatGeodesics::new(&mesh, HeatParams::default()).unwrap();
    let sources = [0u32, 124, 248];
    let d = geo.distances_from(&sources).unwrap();
    let exact: Vec<f64> = mesh
        .positions
        .iter()
        .map(|&q| sources.iter().map(|&s| great_circle(mesh.positions[s as usize], q)).fold(f64::INFINITY, f64::min))
        .collect();
    let (mean, _) = relative_error(&d, &exact, 3.0 * f64::from(mesh.mean_edge_length()));
    let max_abs = d.iter().zip(&exact).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    println!("icosphere 5762 v, 3 sources: mean relative {:.3} %, max abs {max_abs:.4}", 100.0 * mean);
    assert!(mean < 0.05 && max_abs < 0.15, "mean {mean} max abs {max_abs}");
}

// ---- real data ---------------------------------------------------------------------------------

/// Reads a shared-data file as text, or `None` when it is absent (see `vfa_backend::testing`).
fn shared_data(relative: &str) -> Option<String> {
    let bytes = vfa_backend::testing::shared_data_bytes(relative)?;
    Some(String::from_utf8(bytes).unwrap())
}

/// Minimal OBJ reader for `v x y z` and `f a/b c/d e/f` (1-based) lines.
fn parse_obj(text: &str) -> TriMesh {
    let mut mesh = TriMesh::default();
    for line in text.lines() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => {
                let c: Vec<f32> = words.take(3).map(|w| w.parse().unwrap()).collect();
                mesh.positions.push(Vec3::new(c[0], c[1], c[2]));
            }
            Some("f") => {
                let idx: Vec<u32> =
                    words.map(|w| w.split('/').next().unwrap().parse::<u32>().unwrap() - 1).collect();
                assert_eq!(idx.len(), 3, "{line}");
                mesh.triangles.push([idx[0], idx[1], idx[2]]);
            }
            _ => {}
        }
    }
    mesh
}

const UPPER_INNER_LIP: [u32; 11] = [78, 191, 80, 81, 82, 13, 312, 311, 310, 415, 308];
const LOWER_INNER_LIP: [u32; 11] = [78, 95, 88, 178, 87, 14, 317, 402, 318, 324, 308];

fn shares_edge(mesh: &TriMesh, a: u32, b: u32) -> bool {
    mesh.triangles.iter().any(|t| t.contains(&a) && t.contains(&b))
}

fn polyline_length(mesh: &TriMesh, path: &[u32]) -> f64 {
    path.windows(2).map(|w| f64::from(mesh.positions[w[0] as usize].distance(mesh.positions[w[1] as usize]))).sum()
}

#[test]
fn shared_data_cut_mouth_separates_the_lips() {
    let Some(text) = shared_data("avatars/mediapipe-canonical-face/canonical_face_model.obj") else { return };
    let mut mesh = parse_obj(&text);
    assert_eq!((mesh.positions.len(), mesh.triangles.len()), (468, 898));
    assert!(shares_edge(&mesh, 13, 14));
    let euclid = f64::from(mesh.positions[13].distance(mesh.positions[14]));
    let before = HeatGeodesics::new(&mesh, HeatParams::default()).unwrap().distances_from(&[13]).unwrap()[14];

    let lips: std::collections::HashSet<u32> = UPPER_INNER_LIP.iter().chain(&LOWER_INNER_LIP).copied().collect();
    let count = mesh.triangles.len();
    mesh.triangles.retain(|t| !t.iter().all(|v| lips.contains(v)));
    println!("mouth cut: removed {} triangles", count - mesh.triangles.len());
    assert!(!shares_edge(&mesh, 13, 14));

    // 13 and 14 now lie on the mouth's boundary loop, where the Dirichlet heat solution vanishes, so
    // Averaged equals Neumann here; the time factor matters instead. On this coarse mesh (468 vertices,
    // edges 0.12–2.9 cm) the boundary bias grows with t: measured 13→14 / 14→13 = 5.25 / 5.43 cm at
    // m = 1 and 5.01 / 5.68 cm at m = 5.
    let mut rows = Vec::new();
    for (m, asymmetry) in [(1.0, 0.05), (5.0, 0.15)] {
        let geo = HeatGeodesics::new(&mesh, params(m, HeatBoundary::Averaged)).unwrap();
        let d = geo.distances_from(&[13]).unwrap()[14];
        let back = geo.distances_from(&[14]).unwrap()[13];
        rows.push((m, d, back, asymmetry));
    }
    // Paths along the lip rings around either mouth corner (an upper bound on the true geodesic).
    let up = UPPER_INNER_LIP;
    let lo = LOWER_INNER_LIP;
    let via_78 = polyline_length(&mesh, &up[..6]) + polyline_length(&mesh, &lo[..6]);
    let via_308 = polyline_length(&mesh, &up[5..]) + polyline_length(&mesh, &lo[5..]);
    let ring_path = via_78.min(via_308);
    println!(
        "face 13→14: Euclidean {euclid:.3} cm, heat before the cut {before:.3} cm; after the cut \
         (m, 13→14, 14→13) {:?}; along the lip rings via 78 {via_78:.3} cm, via 308 {via_308:.3} cm",
        rows.iter().map(|r| (r.0, r.1, r.2)).collect::<Vec<_>>()
    );
    assert!((euclid - 0.578).abs() < 1e-3);
    assert!(before < 1.5 * euclid, "uncut mouth: {before}");
    for (m, d, back, asymmetry) in rows {
        for x in [d, back] {
            assert!(x > 4.0 * euclid, "m = {m}: {x}");
            assert!(x < 1.15 * ring_path && x > 0.8 * ring_path, "m = {m}: {x} vs ring path {ring_path}");
        }
        assert!((d - back).abs() / d < asymmetry, "m = {m}: {d} vs {back}");
    }
}

#[test]
fn shared_data_iris_patches_are_unreached_from_the_face() {
    let Some(text) = shared_data("avatars/mediapipe-canonical-face/face_model_with_iris.obj") else { return };
    let mesh = parse_obj(&text);
    assert_eq!(mesh.positions.len(), 478);
    let geo = HeatGeodesics::new(&mesh, HeatParams::default()).unwrap();
    assert_eq!(geo.component_count(), 3);
    let d = geo.distances_from(&[1]).unwrap();
    assert!(d[..468].iter().all(|v| v.is_finite()));
    assert!(d[468..].iter().all(|v| v.is_infinite()));
    let d = geo.distances_from(&[468]).unwrap();
    let reached = d.iter().filter(|v| v.is_finite()).count();
    assert_eq!(reached, 5);
}
