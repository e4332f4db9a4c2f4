//! [`ActorModel`]: the shaped head, its rig and albedo, posed per frame into an [`ActorFrame`].

use glam::{Mat3, Vec2, Vec3};
use vfa_geometry::weld::{weld_positions, WeldOptions};

use super::albedo;
use super::parts::{self, build_head, HeadMesh, VertexRule};
use super::rig::{Channel, Rig, JAW_MAX_RAD};
use super::shape::Shaper;
use crate::canonical::CanonicalFace;
use crate::frame::{ActorFrame, Expression, HeadPose, Identity};

/// Albedo atlas size of [`ActorModel::new`] (the face gets 3/4 of it: 768 texels across).
pub const DEFAULT_TEXTURE_SIZE: u32 = 1024;

/// One identity's head, ready to pose.
#[derive(Clone, Debug)]
pub struct ActorModel {
    head: HeadMesh,
    rig: Rig,
    texture: std::sync::Arc<Vec<[f32; 3]>>,
    texture_size: u32,
    /// For each vertex, its welded (position-unique) vertex: UV seams share normals through it.
    weld: Vec<u32>,
}

/// Rotation of the eye for a gaze (x = yaw towards the subject's left, y = pitch up).
fn gaze_rotation(gaze: Vec2) -> Mat3 {
    Mat3::from_rotation_y(gaze.x) * Mat3::from_rotation_x(-gaze.y)
}

impl ActorModel {
    pub fn new(face: &CanonicalFace, identity: &Identity) -> ActorModel {
        ActorModel::with_texture_size(face, identity, DEFAULT_TEXTURE_SIZE)
    }

    /// As [`ActorModel::new`] with another albedo size (tests use small ones; at least 16).
    pub fn with_texture_size(
        face: &CanonicalFace,
        identity: &Identity,
        texture_size: u32,
    ) -> ActorModel {
        let texture_size = texture_size.max(16);
        let shaper = Shaper::new(&face.positions, identity);
        let shaped: Vec<Vec3> = face.positions.iter().map(|&p| shaper.shape(p)).collect();
        let head = build_head(&shaped, &face.uvs, &face.triangles, identity.scale);
        let rig = Rig::new(&head, identity.scale);
        let texture = albedo::paint(
            texture_size,
            &face.positions,
            &face.uvs,
            &face.triangles,
            &head,
            identity,
        );
        // Exact welding only (tolerance 0): the actor's seam copies are bit-identical, and nearby but distinct
        // vertices must keep their own normals.
        let weld = weld_positions(&head.rest, &WeldOptions { relative_tolerance: 0.0 }).map;
        ActorModel {
            head,
            rig,
            texture: std::sync::Arc::new(texture),
            texture_size,
            weld,
        }
    }

    pub fn vertex_count(&self) -> usize {
        self.head.rest.len()
    }

    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.head.triangles
    }

    pub fn head(&self) -> &HeadMesh {
        &self.head
    }

    /// Eyeball centres (subject's right, left) and radius in the head frame, metres.
    pub fn eyes(&self) -> ([Vec3; 2], f32) {
        (self.head.eye_centres, self.head.eye_radius_m)
    }

    /// The posed vertex positions in the head frame.
    pub fn positions(&self, e: &Expression) -> Vec<Vec3> {
        let head = &self.head;
        let rig = &self.rig;
        let weights = [
            e.smile,
            e.pucker,
            e.lip_press,
            e.brow_raise,
            e.brow_furrow,
            e.cheek_puff,
        ];
        debug_assert_eq!(Channel::CheekPuff as usize, 5);
        let blink = [e.blink_right.clamp(0.0, 1.0), e.blink_left.clamp(0.0, 1.0)];
        let jaw_angle = e.jaw_open.clamp(0.0, 1.0) * JAW_MAX_RAD;
        let mut out = head.rest.clone();
        for (v, p) in out.iter_mut().enumerate() {
            if head.rules[v] != VertexRule::Skin {
                continue;
            }
            let d = &rig.deltas[v];
            let mut q = *p;
            for (c, w) in weights.iter().enumerate() {
                q += d[c] * *w;
            }
            q += rig.blink[v][0] * blink[0] + rig.blink[v][1] * blink[1];
            let w = rig.jaw_weight[v];
            if w > 0.0 && jaw_angle > 0.0 {
                let open = jaw_angle / JAW_MAX_RAD;
                q = rig.jaw_pivot
                    + Mat3::from_rotation_x(jaw_angle * w) * (q - rig.jaw_pivot)
                    + rig.jaw_glide * (open * w);
            }
            *p = q;
        }
        let lips = super::loops::INNER_LIPS;
        let mouth_centre = lips.iter().map(|&l| out[l as usize]).sum::<Vec3>() / lips.len() as f32;
        let eye_rot = gaze_rotation(e.gaze);
        for v in 0..out.len() {
            let at = |i: u32, out: &[Vec3]| out.get(i as usize).copied().unwrap_or(Vec3::ZERO);
            out[v] = match head.rules[v] {
                VertexRule::Skin => continue,
                VertexRule::Copy(src) => at(src, &out),
                VertexRule::Cavity {
                    lip,
                    shrink,
                    back_m,
                } => at(lip, &out).lerp(mouth_centre, shrink) - Vec3::Z * back_m,
                VertexRule::MouthBack { back_m } => mouth_centre - Vec3::Z * back_m,
                VertexRule::Socket {
                    eye,
                    lid,
                    shrink,
                    back_m,
                } => at(lid, &out).lerp(head.eye_centres[eye], shrink) - Vec3::Z * back_m,
                VertexRule::SocketBack { eye, offset } => head.eye_centres[eye] + offset,
                VertexRule::Eyeball { eye, local } => head.eye_centres[eye] + eye_rot * local,
            };
        }
        out
    }

    /// The 478 landmarks for posed `positions`: the face vertices, then per eye (right, left) the iris
    /// centre and its edge points towards +X, +Y, −X, −Y of the eye (MediaPipe's order).
    pub fn landmarks(&self, positions: &[Vec3], gaze: Vec2) -> Vec<Vec3> {
        let mut out: Vec<Vec3> = positions.iter().take(468).copied().collect();
        let rot = gaze_rotation(gaze);
        let r = self.head.eye_radius_m;
        let ri = parts::IRIS_RADIUS_M * r / parts::EYEBALL_RADIUS_M;
        let h = (r * r - ri * ri).max(0.0).sqrt();
        for c in self.head.eye_centres {
            out.push(c + rot * Vec3::new(0.0, 0.0, r));
            for local in [
                Vec3::new(ri, 0.0, h),
                Vec3::new(0.0, ri, h),
                Vec3::new(-ri, 0.0, h),
                Vec3::new(0.0, -ri, h),
            ] {
                out.push(c + rot * local);
            }
        }
        out
    }

    pub fn pose(&self, expression: &Expression, pose: HeadPose) -> ActorFrame {
        let positions = self.positions(expression);
        let landmarks = self.landmarks(&positions, expression.gaze);
        ActorFrame {
            positions,
            triangles: self.head.triangles.clone(),
            uvs: self.head.uvs.clone(),
            texture: self.texture.clone(),
            texture_size: self.texture_size,
            landmarks,
            pose,
            expression: *expression,
        }
    }

    /// Smooth vertex normals of posed `positions` (area-weighted, shared across UV seams).
    pub fn vertex_normals(&self, positions: &[Vec3]) -> Vec<Vec3> {
        let mut acc = vec![Vec3::ZERO; positions.len()];
        for t in &self.head.triangles {
            let [a, b, c] = t.map(|i| positions.get(i as usize).copied().unwrap_or(Vec3::ZERO));
            let n = (b - a).cross(c - a);
            for &i in t {
                if let Some(&w) = self.weld.get(i as usize) {
                    if let Some(slot) = acc.get_mut(w as usize) {
                        *slot += n;
                    }
                }
            }
        }
        self.weld
            .iter()
            .map(|&w| {
                acc.get(w as usize)
                    .copied()
                    .unwrap_or(Vec3::Z)
                    .normalize_or(Vec3::Z)
            })
            .collect()
    }
}
