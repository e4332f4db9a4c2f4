//! The actor model on MediaPipe's canonical face (built here from the shared-data OBJ, the same mesh as
//! the .binarypb the daemon loads).
#![allow(clippy::unwrap_used)]

use std::collections::HashMap;

use glam::{Affine3A, Vec2, Vec3};
use vfa_geometry::weld::{weld_positions, WeldOptions};
use vfa_synth::actor::parts::Part;
use vfa_synth::actor::ActorModel;
use vfa_synth::canonical::CanonicalFace;
use vfa_synth::{Expression, HeadPose, Identity};

fn canonical_face_shared_data() -> Option<CanonicalFace> {
    let path = vfa_backend::testing::shared_data(
        "avatars/mediapipe-canonical-face/canonical_face_model.obj",
    )?;
    let obj = std::fs::read_to_string(path).unwrap();
    let mut positions = Vec::new();
    let mut vts = Vec::new();
    let mut triangles = Vec::new();
    let mut uv_of = HashMap::new();
    for line in obj.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        match f.first() {
            Some(&"v") => positions.push(
                Vec3::new(
                    f[1].parse().unwrap(),
                    f[2].parse().unwrap(),
                    f[3].parse().unwrap(),
                ) * 0.01,
            ),
            Some(&"vt") => vts.push(Vec2::new(
                f[1].parse().unwrap(),
                1.0 - f[2].parse::<f32>().unwrap(),
            )),
            Some(&"f") => {
                let mut t = [0u32; 3];
                for k in 0..3 {
                    let mut it = f[k + 1].split('/');
                    let v: u32 = it.next().unwrap().parse::<u32>().unwrap() - 1;
                    let vt: usize = it.next().unwrap().parse::<usize>().unwrap() - 1;
                    uv_of.insert(v, vt);
                    t[k] = v;
                }
                triangles.push(t);
            }
            _ => {}
        }
    }
    let uvs = (0..positions.len() as u32)
        .map(|v| vts[uv_of[&v]])
        .collect();
    Some(CanonicalFace {
        positions,
        uvs,
        triangles,
        procrustes_weights: Vec::new(),
    })
}

fn pose() -> HeadPose {
    HeadPose {
        camera_from_head: Affine3A::from_translation(Vec3::new(0.0, 0.0, 0.6)),
    }
}

fn model(face: &CanonicalFace, identity: &Identity) -> ActorModel {
    ActorModel::with_texture_size(face, identity, 64)
}

#[test]
fn actor_topology_is_constant_across_expressions_shared_data() {
    let Some(face) = canonical_face_shared_data() else {
        return;
    };
    let m = model(&face, &Identity::from_seed(5, false));
    let a = m.pose(&Expression::default(), pose());
    let b = m.pose(
        &Expression {
            jaw_open: 1.0,
            smile: 0.7,
            pucker: 0.3,
            lip_press: 0.2,
            brow_raise: 0.8,
            brow_furrow: 0.4,
            blink_left: 1.0,
            blink_right: 0.5,
            cheek_puff: 0.6,
            gaze: Vec2::new(0.3, -0.2),
        },
        pose(),
    );
    assert_eq!(a.positions.len(), b.positions.len());
    assert_eq!(a.triangles, b.triangles);
    assert_eq!(a.uvs, b.uvs);
    assert_eq!(a.landmarks.len(), 478);
    assert_eq!(b.landmarks.len(), 478);
    assert_eq!(a.texture.len(), (a.texture_size * a.texture_size) as usize);
    assert!(b.positions.iter().all(|p| p.is_finite()));
    // Every triangle references a vertex and is not degenerate at rest.
    for t in &a.triangles {
        let [p, q, r] = t.map(|i| a.positions[i as usize]);
        assert!((q - p).cross(r - p).length() > 1e-10, "{t:?}");
    }
}

#[test]
fn actor_neutral_face_vertices_are_the_canonical_vertices_shared_data() {
    let Some(face) = canonical_face_shared_data() else {
        return;
    };
    let m = model(&face, &Identity::neutral());
    let f = m.pose(&Expression::default(), pose());
    for i in 0..468 {
        assert!(
            (f.positions[i] - face.positions[i]).length() < 1e-7,
            "vertex {i}"
        );
        assert_eq!(f.landmarks[i], f.positions[i]);
    }
    // A seeded identity changes the shape, smoothly (no vertex moves more than 2 cm).
    let g = model(&face, &Identity::from_seed(9, false)).pose(&Expression::default(), pose());
    let moved: Vec<f32> = (0..468)
        .map(|i| (g.positions[i] - face.positions[i]).length())
        .collect();
    assert!(moved.iter().any(|&d| d > 1e-4));
    assert!(moved.iter().all(|&d| d < 0.02));
}

#[test]
fn actor_jaw_open_moves_the_chin_down_and_keeps_the_forehead_shared_data() {
    let Some(face) = canonical_face_shared_data() else {
        return;
    };
    let m = model(&face, &Identity::neutral());
    let closed = m.pose(&Expression::default(), pose());
    let open = m.pose(
        &Expression {
            jaw_open: 1.0,
            ..Default::default()
        },
        pose(),
    );
    let chin = open.landmarks[152] - closed.landmarks[152];
    // The chin turns 25° about a hinge between the tragus points (234, 454), plus the condyle glide.
    let pivot = Vec3::new(0.0, closed.landmarks[234].y, closed.landmarks[234].z);
    let c = closed.landmarks[152] - pivot;
    let a = 25f32.to_radians();
    let rotated = Vec3::new(
        0.0,
        c.y * a.cos() - c.z * a.sin(),
        c.y * a.sin() + c.z * a.cos(),
    );
    let expected = rotated - c + vfa_synth::actor::rig::JAW_GLIDE_M;
    assert!((chin - expected).length() < 1e-5, "{chin} vs {expected}");
    assert!(chin.y < -0.025, "{chin}");
    assert_eq!(open.landmarks[10], closed.landmarks[10]);
    // The lips part: lower inner lip down, upper inner lip fixed.
    assert_eq!(open.landmarks[13], closed.landmarks[13]);
    assert!(open.landmarks[14].y < closed.landmarks[14].y - 0.015);
}

#[test]
fn actor_blink_closes_the_lid_gap_shared_data() {
    let Some(face) = canonical_face_shared_data() else {
        return;
    };
    let m = model(&face, &Identity::from_seed(2, false));
    let gap = |f: &vfa_synth::ActorFrame, a: usize, b: usize| {
        (f.landmarks[a] - f.landmarks[b]).truncate().length()
    };
    let open = m.pose(&Expression::default(), pose());
    let shut = m.pose(
        &Expression {
            blink_right: 1.0,
            ..Default::default()
        },
        pose(),
    );
    assert!(gap(&open, 159, 145) > 0.005);
    assert!(gap(&shut, 159, 145) < 1e-6, "{}", gap(&shut, 159, 145));
    // Only the right eye closed.
    assert!((gap(&shut, 386, 374) - gap(&open, 386, 374)).abs() < 1e-6);
}

#[test]
fn actor_gaze_turns_the_iris_landmarks_shared_data() {
    let Some(face) = canonical_face_shared_data() else {
        return;
    };
    let m = model(&face, &Identity::neutral());
    let (centres, radius) = m.eyes();
    let ahead = m.pose(&Expression::default(), pose());
    // Iris centres sit on the eyeball front, between the eye corners.
    for (eye, corners) in [(468, [33, 133]), (473, [263, 362])] {
        let c = ahead.landmarks[eye];
        let (a, b) = (ahead.landmarks[corners[0]], ahead.landmarks[corners[1]]);
        assert!(c.x > a.x.min(b.x) && c.x < a.x.max(b.x));
        assert!((c - centres[(eye - 468) / 5]).length() - radius < 1e-6);
    }
    // Edge order: +X, +Y, −X, −Y.
    assert!(
        ahead.landmarks[469].x > ahead.landmarks[468].x
            && ahead.landmarks[471].x < ahead.landmarks[468].x
    );
    assert!(
        ahead.landmarks[470].y > ahead.landmarks[468].y
            && ahead.landmarks[472].y < ahead.landmarks[468].y
    );
    let yaw = 0.3f32;
    let left = m.pose(
        &Expression {
            gaze: Vec2::new(yaw, 0.0),
            ..Default::default()
        },
        pose(),
    );
    let moved = left.landmarks[468] - centres[0];
    assert!((moved.x - radius * yaw.sin()).abs() < 1e-6, "{moved}");
    let up = m.pose(
        &Expression {
            gaze: Vec2::new(0.0, 0.2),
            ..Default::default()
        },
        pose(),
    );
    assert!(up.landmarks[473].y > ahead.landmarks[473].y);
}

/// Welds vertices at identical positions and returns directed-edge counts.
fn welded_edges(positions: &[Vec3], triangles: &[[u32; 3]]) -> HashMap<(u32, u32), u32> {
    let id = weld_positions(positions, &WeldOptions { relative_tolerance: 0.0 }).map;
    let mut edges = HashMap::new();
    for t in triangles {
        for k in 0..3 {
            *edges
                .entry((id[t[k] as usize], id[t[(k + 1) % 3] as usize]))
                .or_insert(0) += 1;
        }
    }
    edges
}

#[test]
fn actor_mesh_is_closed_and_consistently_oriented_after_welding_shared_data() {
    let Some(face) = canonical_face_shared_data() else {
        return;
    };
    let m = model(&face, &Identity::from_seed(4, false));
    for e in [
        Expression::default(),
        Expression {
            jaw_open: 0.7,
            smile: 0.5,
            ..Default::default()
        },
    ] {
        let f = m.pose(&e, pose());
        let edges = welded_edges(&f.positions, &f.triangles);
        for (&(a, b), &n) in &edges {
            assert_eq!(n, 1, "directed edge {a}->{b} used {n} times");
            assert_eq!(
                edges.get(&(b, a)),
                Some(&1),
                "edge {a}->{b} has no opposite: open or misoriented"
            );
        }
    }
    // Outward orientation: the signed volume of the whole (closed) mesh is positive, roughly a head's.
    let f = m.pose(&Expression::default(), pose());
    let volume: f32 = f
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| f.positions[i as usize]);
            a.dot(b.cross(c)) / 6.0
        })
        .sum();
    assert!(volume > 0.002 && volume < 0.01, "volume {volume} m³");
}

#[test]
fn actor_parts_and_mouth_cavity_are_where_expected_shared_data() {
    let Some(face) = canonical_face_shared_data() else {
        return;
    };
    let m = model(&face, &Identity::neutral());
    let head = m.head();
    for part in [
        Part::Face,
        Part::Skull,
        Part::Mouth,
        Part::Socket,
        Part::Eyeball,
        Part::Ear,
        Part::Neck,
    ] {
        assert!(head.parts.contains(&part), "{part:?}");
    }
    // The back of the skull lies well behind the face (a head, not a mask).
    let back = head.rest.iter().map(|p| p.z).fold(f32::INFINITY, f32::min);
    assert!(back < -0.12, "{back}");
    // With the jaw open the cavity lies behind the lips, inside the head.
    let f = m.pose(
        &Expression {
            jaw_open: 1.0,
            ..Default::default()
        },
        pose(),
    );
    for (i, p) in f.positions.iter().enumerate() {
        if head.parts[i] == Part::Mouth {
            assert!(p.z < f.landmarks[13].z.max(f.landmarks[14].z) + 1e-6);
        }
    }
}

#[test]
fn actor_model_is_deterministic_shared_data() {
    let Some(face) = canonical_face_shared_data() else {
        return;
    };
    let e = Expression {
        smile: 0.4,
        ..Default::default()
    };
    let a = model(&face, &Identity::from_seed(17, false)).pose(&e, pose());
    let b = model(&face, &Identity::from_seed(17, false)).pose(&e, pose());
    assert_eq!(a, b);
    let c = model(&face, &Identity::from_seed(18, false)).pose(&e, pose());
    assert_ne!(a.texture, c.texture);
}
