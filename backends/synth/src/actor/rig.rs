//! The expression rig: per-vertex displacements at full activation of each expression channel (a
//! linear blendshape basis built from smooth fields centred on landmarks), blink displacements that
//! carry the upper lids onto the lower lids, and jaw weights for the jaw rotation.

use glam::{Vec2, Vec3};

use super::field::{gauss, polygon_signed_distance, smoothstep};
use super::loops;
use super::parts::{HeadMesh, Part, VertexRule};

/// Jaw rotation at `jaw_open` = 1.
pub const JAW_MAX_RAD: f32 = 25.0 * std::f32::consts::PI / 180.0;
/// Condyle glide at `jaw_open` = 1 (head frame, m at scale 1): the jaw slides forward and down as it
/// opens, so the chin drops rather than swinging back (pure rotation about the hinge moves it mostly
/// backwards).
pub const JAW_GLIDE_M: glam::Vec3 = glam::Vec3::new(0.0, -0.008, 0.02);

/// Expression channels with a displacement basis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    Smile = 0,
    Pucker = 1,
    LipPress = 2,
    BrowRaise = 3,
    BrowFurrow = 4,
    CheekPuff = 5,
}
pub const CHANNELS: usize = 6;

#[derive(Clone, Debug)]
pub struct Rig {
    /// `[vertex][channel]` displacement at activation 1 (head frame, m). Zero for non-skin vertices.
    pub deltas: Vec<[Vec3; CHANNELS]>,
    /// `[vertex][eye]` displacement at blink 1 (eye 0 = the subject's right).
    pub blink: Vec<[Vec3; 2]>,
    /// Fraction of the jaw rotation each vertex follows.
    pub jaw_weight: Vec<f32>,
    /// A point on the jaw hinge axis (the axis is parallel to X).
    pub jaw_pivot: Vec3,
    /// [`JAW_GLIDE_M`] at this head's scale.
    pub jaw_glide: Vec3,
}

fn lm(mesh: &HeadMesh, i: u32) -> Vec3 {
    mesh.rest.get(i as usize).copied().unwrap_or(Vec3::ZERO)
}

fn xy(p: Vec3) -> Vec2 {
    Vec2::new(p.x, p.y)
}

/// The jaw weight: 0 above the mouth line, 1 below; the transition is sharp between the lips and wide
/// over the cheeks, and fades out towards the back of the head.
fn jaw_weight(p: Vec3, mouth: &MouthLine, scale: f32) -> f32 {
    let ax = p.x.abs();
    let inside = smoothstep(0.8 * mouth.half_width, 1.5 * mouth.half_width, ax);
    let y_c = if ax < mouth.half_width {
        let f = (ax / mouth.half_width).powi(2);
        mouth.centre_y + (mouth.corner_y - mouth.centre_y) * f
    } else {
        mouth.corner_y - 0.004 * scale * inside
    };
    let band = (0.0012 + 0.022 * inside) * scale;
    let w = smoothstep(y_c + band, y_c - band, p.y);
    w * smoothstep(-0.08 * scale, -0.035 * scale, p.z)
}

struct MouthLine {
    half_width: f32,
    centre_y: f32,
    corner_y: f32,
}

impl Rig {
    pub fn new(mesh: &HeadMesh, scale: f32) -> Rig {
        let s = scale;
        let n = mesh.rest.len();
        let upper = lm(mesh, loops::UPPER_INNER_LIP);
        let lower = lm(mesh, loops::LOWER_INNER_LIP);
        let corners = loops::MOUTH_CORNERS.map(|i| lm(mesh, i));
        let mouth = MouthLine {
            half_width: 0.5 * (corners[1].x - corners[0].x).abs(),
            centre_y: 0.5 * (upper.y + lower.y),
            corner_y: 0.5 * (corners[0].y + corners[1].y),
        };
        let mouth_centre = 0.5 * (upper + lower);
        let outer_lips: Vec<Vec2> = loops::OUTER_LIPS.iter().map(|&i| xy(lm(mesh, i))).collect();
        let tragus = [lm(mesh, loops::RIGHT_TRAGUS), lm(mesh, loops::LEFT_TRAGUS)];
        let jaw_pivot = Vec3::new(
            0.0,
            0.5 * (tragus[0].y + tragus[1].y),
            0.5 * (tragus[0].z + tragus[1].z),
        );

        let mut jaw = vec![0.0; n];
        let mut deltas = vec![[Vec3::ZERO; CHANNELS]; n];
        let mut blink = vec![[Vec3::ZERO; 2]; n];
        let cheeks = loops::CHEEKS.map(|i| lm(mesh, i));
        let lower_cheeks = loops::LOWER_CHEEKS.map(|i| lm(mesh, i));
        let brows = loops::BROW_CENTRES.map(|i| lm(mesh, i));
        let inner_brows = loops::INNER_BROWS.map(|i| lm(mesh, i));
        let lid_tops = [lm(mesh, 159), lm(mesh, 386)];
        for v in 0..n {
            let part = mesh.parts[v];
            if mesh.rules[v] != VertexRule::Skin || matches!(part, Part::Neck | Part::Ear) {
                continue;
            }
            let p = mesh.rest[v];
            // Jaw: lips are split exactly by the mouth line (their vertices are close together).
            let in_lips = polygon_signed_distance(xy(p), &outer_lips) < 0.0 && part == Part::Face;
            jaw[v] = if in_lips && p.x.abs() < 0.85 * mouth.half_width {
                let f = (p.x.abs() / mouth.half_width).powi(2);
                let y_c = mouth.centre_y + (mouth.corner_y - mouth.centre_y) * f;
                if p.y < y_c {
                    1.0
                } else {
                    0.0
                }
            } else {
                jaw_weight(p, &mouth, s)
            };
            let d = &mut deltas[v];
            let front = smoothstep(-0.01 * s, 0.015 * s, p.z);
            for side in 0..2 {
                let sign = if side == 0 { -1.0 } else { 1.0 };
                // Smile: corners up, out and back; cheeks up.
                let wc = gauss((p - corners[side]).length(), 0.012 * s) * front;
                let wk = gauss((p - cheeks[side]).length(), 0.018 * s) * front;
                d[Channel::Smile as usize] += Vec3::new(sign * 0.006, 0.005, -0.002) * s * wc
                    + Vec3::new(sign * 0.001, 0.004, 0.002) * s * wk;
                // Brow raise: the brow and, less, the forehead; nothing at the lid margin.
                let b = brows[side];
                let lift = (-((p.x - b.x) / (0.03 * s)).powi(2)).exp()
                    * smoothstep(lid_tops[side].y + 0.003 * s, b.y, p.y)
                    * (1.0 - 0.6 * smoothstep(b.y, b.y + 0.04 * s, p.y))
                    * front;
                d[Channel::BrowRaise as usize] += Vec3::new(0.0, 0.008, 0.0005) * s * lift;
                // Brow furrow: inner brows down and together.
                let wf = gauss((p - inner_brows[side]).length(), 0.013 * s) * front;
                d[Channel::BrowFurrow as usize] += Vec3::new(-sign * 0.003, -0.004, 0.001) * s * wf;
                // Cheek puff: the lower cheeks outwards.
                let wp = gauss((p - lower_cheeks[side]).length(), 0.02 * s) * front;
                d[Channel::CheekPuff as usize] += Vec3::new(sign * 0.006, -0.001, 0.004) * s * wp;
            }
            // Lips: pucker pushes them forward and together; press squeezes them onto each other.
            let w_mouth = (-(p.x / (0.03 * s)).powi(2)
                - ((p.y - mouth_centre.y) / (0.018 * s)).powi(2))
            .exp()
                * front;
            d[Channel::Pucker as usize] =
                Vec3::new(-p.x * 0.35, -(p.y - mouth_centre.y) * 0.2, 0.009 * s) * w_mouth;
            let w_lipband = (-(p.x / (0.028 * s)).powi(2)
                - ((p.y - mouth_centre.y) / (0.01 * s)).powi(2))
            .exp()
                * front;
            d[Channel::LipPress as usize] =
                Vec3::new(0.0, 0.0025 * s * (2.0 * jaw[v] - 1.0), -0.001 * s) * w_lipband;
        }
        // Blink: every vertex above an upper lid follows its nearest upper-lid vertex, fading with distance.
        for (eye, (upper, lower)) in [
            (loops::RIGHT_UPPER_LID, loops::RIGHT_LOWER_LID),
            (loops::LEFT_UPPER_LID, loops::LEFT_LOWER_LID),
        ]
        .iter()
        .enumerate()
        {
            let ups: Vec<Vec3> = upper.iter().map(|&i| lm(mesh, i)).collect();
            let lows: Vec<Vec3> = lower.iter().map(|&i| lm(mesh, i)).collect();
            let centre_x = ups[3].x;
            for (v, slot) in blink.iter_mut().enumerate().take(468) {
                let p = mesh.rest[v];
                if lower.contains(&(v as u32)) {
                    continue;
                }
                let Some((k, dist)) = ups
                    .iter()
                    .enumerate()
                    .map(|(k, u)| (k, (p - *u).length()))
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                else {
                    continue;
                };
                let on_lid = upper.contains(&(v as u32));
                if !on_lid
                    && (p.y < ups[k].y || dist > 0.015 * s || (p.x - centre_x).abs() > 0.02 * s)
                {
                    continue;
                }
                let w = if on_lid { 1.0 } else { gauss(dist, 0.0045 * s) };
                // Bulge forward over the eyeball, most in the middle of the lid.
                let middle = 1.0 - (k as f32 - 3.0).abs() / 4.0;
                slot[eye] = (lows[k] - ups[k]) * w + Vec3::Z * 0.0018 * s * w * middle;
            }
        }
        Rig {
            deltas,
            blink,
            jaw_weight: jaw,
            jaw_pivot,
            jaw_glide: JAW_GLIDE_M * s,
        }
    }
}
