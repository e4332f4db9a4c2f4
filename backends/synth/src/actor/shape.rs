//! Identity deformations of the canonical face: smooth, local displacement fields centred on landmarks
//! of the canonical shape. Every offset of [`Identity`] at 0 (and scale, width at 1) leaves the face
//! exactly canonical.

use glam::Vec3;

use super::field::{gauss, smoothstep};
use super::loops;
use crate::frame::Identity;

fn at(canonical: &[Vec3], i: u32) -> Vec3 {
    canonical.get(i as usize).copied().unwrap_or(Vec3::ZERO)
}

fn mean(canonical: &[Vec3], ids: &[u32]) -> Vec3 {
    ids.iter().map(|&i| at(canonical, i)).sum::<Vec3>() / ids.len().max(1) as f32
}

/// Where the shape fields are centred (canonical metres).
struct Centres {
    nose_tip: Vec3,
    eyes: [Vec3; 2],
    brows: [Vec3; 2],
    mouth: Vec3,
}

impl Centres {
    fn new(c: &[Vec3]) -> Centres {
        Centres {
            nose_tip: at(c, loops::NOSE_TIP),
            eyes: [
                mean(c, &loops::RIGHT_EYE_CORNERS),
                mean(c, &loops::LEFT_EYE_CORNERS),
            ],
            brows: [at(c, loops::BROW_CENTRES[0]), at(c, loops::BROW_CENTRES[1])],
            mouth: (at(c, loops::UPPER_INNER_LIP) + at(c, loops::LOWER_INNER_LIP)) * 0.5,
        }
    }
}

/// Shapes one point given in canonical coordinates. Applies to any point of the head (skull, ears),
/// so parts built around the face follow it.
fn shape_point(p0: Vec3, c: &Centres, id: &Identity) -> Vec3 {
    let mut p = p0;
    // Nose: longer noses protrude further and drop their tip a little.
    let w_nose = gauss((p0 - c.nose_tip).length(), 0.014)
        * smoothstep(c.nose_tip.z - 0.035, c.nose_tip.z - 0.01, p0.z);
    p.z += 0.005 * id.nose_length * w_nose;
    p.y -= 0.002 * id.nose_length * w_nose;
    // Nose width: widen the alae around the nostrils.
    let ala_y = c.nose_tip.y - 0.006;
    let w_ala = (-(p0.x / 0.022).powi(2) - ((p0.y - ala_y) / 0.012).powi(2)).exp()
        * smoothstep(c.nose_tip.z - 0.04, c.nose_tip.z - 0.02, p0.z);
    p.x += p0.x * 0.18 * id.nose_width * w_ala;
    // Eye spacing: move each eye region sideways.
    for e in c.eyes {
        let w = gauss((p0 - e).length(), 0.016);
        p.x += e.x.signum() * 0.0025 * id.eye_spacing * w;
    }
    // Brow height.
    for b in c.brows {
        let w = (-((p0.x - b.x) / 0.03).powi(2)).exp()
            * gauss(p0.y - b.y, 0.012)
            * smoothstep(-0.02, 0.01, p0.z);
        p.y += 0.004 * id.brow_height * w;
    }
    // Lip fullness: lips grow away from the mouth line and forwards.
    let w_lip = (-(p0.x / 0.028).powi(2) - ((p0.y - c.mouth.y) / 0.012).powi(2)).exp()
        * smoothstep(c.mouth.z - 0.03, c.mouth.z - 0.01, p0.z);
    p.y += (p0.y - c.mouth.y) * 0.25 * id.lip_fullness * w_lip;
    p.z += 0.002 * id.lip_fullness * w_lip;
    // Jaw width: widen the lower face.
    p.x *= 1.0 + 0.07 * id.jaw_width * smoothstep(-0.02, -0.07, p0.y);
    // Chin length: lengthen below the lower lip.
    p.y -= 0.008 * id.chin_length * smoothstep(-0.055, -0.09, p0.y);
    p.x *= id.width;
    p * id.scale
}

/// Shapes points given in canonical coordinates (the face's vertices, or parts placed relative to
/// the canonical face) with the identity; `canonical` are the 468 canonical face vertices.
pub struct Shaper {
    centres: Centres,
    identity: Identity,
}

impl Shaper {
    pub fn new(canonical: &[Vec3], identity: &Identity) -> Shaper {
        Shaper {
            centres: Centres::new(canonical),
            identity: identity.clone(),
        }
    }

    pub fn shape(&self, p: Vec3) -> Vec3 {
        shape_point(p, &self.centres, &self.identity)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn grid() -> Vec<Vec3> {
        (0..468)
            .map(|i| {
                Vec3::new(
                    (i % 20) as f32 * 0.008 - 0.08,
                    (i / 20) as f32 * 0.008 - 0.09,
                    0.05,
                )
            })
            .collect()
    }

    #[test]
    fn neutral_identity_leaves_points_unchanged() {
        let c = grid();
        let s = Shaper::new(&c, &Identity::neutral());
        for p in &c {
            assert_eq!(s.shape(*p), *p);
        }
    }

    #[test]
    fn scale_and_width_act_as_stated() {
        let c = grid();
        let id = Identity {
            scale: 1.1,
            width: 1.2,
            ..Identity::neutral()
        };
        let s = Shaper::new(&c, &id);
        let p = Vec3::new(0.05, 0.06, 0.02);
        let q = s.shape(p);
        assert!((q - Vec3::new(0.05 * 1.2 * 1.1, 0.06 * 1.1, 0.02 * 1.1)).length() < 1e-6);
    }

    #[test]
    fn chin_length_moves_only_the_lower_face() {
        let c = grid();
        let id = Identity {
            chin_length: 1.0,
            ..Identity::neutral()
        };
        let s = Shaper::new(&c, &id);
        let chin = Vec3::new(0.0, -0.094, 0.043);
        assert!((s.shape(chin).y - (chin.y - 0.008)).abs() < 1e-6);
        let forehead = Vec3::new(0.0, 0.08, 0.045);
        assert_eq!(s.shape(forehead), forehead);
    }
}
