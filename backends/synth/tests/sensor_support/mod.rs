//! A stand-in actor for the sensor and backend tests: a textured ellipsoid "head" with 478 landmark points,
//! so the simulator can be tested without the real head model.
#![allow(dead_code)]

use glam::{Affine3A, Mat3, Vec2, Vec3};
use vfa_synth::{ActorFrame, Expression, HeadPose};

/// Frontal pose at `distance_m` in front of the colour camera: head +Y → camera −y, head +Z → camera −z.
pub fn frontal_pose(offset: Vec3, distance_m: f32) -> HeadPose {
    HeadPose {
        camera_from_head: Affine3A::from_mat3_translation(
            Mat3::from_diagonal(Vec3::new(1.0, -1.0, -1.0)),
            offset + Vec3::new(0.0, 0.0, distance_m),
        ),
    }
}

/// An ellipsoid with semi-axes `radii` (head frame), `rings`×`segments` UV sphere, outward
/// counter-clockwise triangles, a checker texture; landmarks are 478 vertices of the front half.
pub fn ellipsoid_frame(radii: Vec3, pose: HeadPose) -> ActorFrame {
    let (rings, segments) = (40u32, 64u32);
    let mut positions = Vec::new();
    let mut uvs = Vec::new();
    for j in 0..=rings {
        let theta = std::f32::consts::PI * j as f32 / rings as f32; // 0 at +Y (top)
        for i in 0..=segments {
            let phi = std::f32::consts::TAU * i as f32 / segments as f32;
            let dir = Vec3::new(
                theta.sin() * phi.sin(),
                theta.cos(),
                theta.sin() * phi.cos(),
            );
            positions.push(dir * radii);
            uvs.push(Vec2::new(
                i as f32 / segments as f32,
                j as f32 / rings as f32,
            ));
        }
    }
    let row = segments + 1;
    let mut triangles = Vec::new();
    for j in 0..rings {
        for i in 0..segments {
            let a = j * row + i;
            let (b, c, d) = (a + 1, a + row, a + row + 1);
            // Seen from outside, going down (c) then right (d) is counter-clockwise.
            triangles.push([a, c, d]);
            triangles.push([a, d, b]);
        }
    }
    let size = 64u32;
    let texture = (0..size * size)
        .map(|k| {
            let (x, y) = (k % size, k / size);
            if ((x / 8) + (y / 8)) % 2 == 0 {
                [0.75, 0.55, 0.45]
            } else {
                [0.55, 0.38, 0.30]
            }
        })
        .collect::<Vec<_>>();
    let texture = std::sync::Arc::new(texture);
    let landmarks = positions
        .iter()
        .copied()
        .filter(|p| p.z > 0.0)
        .step_by(2)
        .take(478)
        .collect::<Vec<_>>();
    assert_eq!(landmarks.len(), 478);
    ActorFrame {
        positions,
        triangles,
        uvs,
        texture,
        texture_size: size,
        landmarks,
        pose,
        expression: Expression::default(),
    }
}

/// A sphere of radius `r` centred `distance_m` in front of the colour camera.
pub fn sphere_frame(r: f32, distance_m: f32) -> ActorFrame {
    ellipsoid_frame(Vec3::splat(r), frontal_pose(Vec3::ZERO, distance_m))
}

/// An actor out of every camera's view (behind the device), leaving only the room.
pub fn empty_room_frame() -> ActorFrame {
    ellipsoid_frame(Vec3::splat(0.05), frontal_pose(Vec3::ZERO, -1.0))
}
