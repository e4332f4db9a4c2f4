//! The procedural albedo over the head's UV atlas (see `parts.rs` for the layout), linear RGB.
//!
//! The face region is painted as a function of the canonical (unshaped) surface point under each
//! texel: skin with low-frequency variation and fine detail, brows, lash lines, lips, nostrils, cheek
//! colour, a hairline. Real faces have their contrast at the eyes, brows, nostrils and lips, and the
//! landmarker relies on it, so those features are drawn with clear edges.

use glam::{Vec2, Vec3};

use super::field::{
    fbm, gauss, polygon_signed_distance, polyline_distance, smoothstep, value_noise,
};
use super::loops;
use super::parts::{self, HeadMesh};
use crate::frame::Identity;

type Rgb = [f32; 3];

fn mix(a: Rgb, b: Rgb, t: f32) -> Rgb {
    let t = t.clamp(0.0, 1.0);
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}

fn mul(a: Rgb, k: f32) -> Rgb {
    a.map(|c| (c * k).clamp(0.0, 1.0))
}

fn luma(a: Rgb) -> f32 {
    0.2126 * a[0] + 0.7152 * a[1] + 0.0722 * a[2]
}

/// Features of the canonical face in frontal (x, y) projection.
struct FaceFeatures {
    outer_lips: Vec<Vec2>,
    inner_lips: Vec<Vec2>,
    brows: [Vec<Vec2>; 2],
    upper_lids: [Vec<Vec2>; 2],
    lower_lids: [Vec<Vec2>; 2],
    nostrils: [Vec3; 2],
    cheeks: [Vec3; 2],
    lid_tops: [f32; 2],
    brow_ys: [f32; 2],
    top_y: f32,
}

fn pts(canonical: &[Vec3], ids: &[u32]) -> Vec<Vec2> {
    ids.iter()
        .map(|&i| {
            canonical
                .get(i as usize)
                .map(|p| Vec2::new(p.x, p.y))
                .unwrap_or(Vec2::ZERO)
        })
        .collect()
}

fn mean3(canonical: &[Vec3], ids: &[u32]) -> Vec3 {
    ids.iter()
        .map(|&i| canonical.get(i as usize).copied().unwrap_or(Vec3::ZERO))
        .sum::<Vec3>()
        / ids.len() as f32
}

impl FaceFeatures {
    fn new(c: &[Vec3]) -> FaceFeatures {
        let lid = |corner0: u32, upper: &[u32], corner1: u32| {
            let mut ids = vec![corner0];
            ids.extend_from_slice(upper);
            ids.push(corner1);
            pts(c, &ids)
        };
        let y = |i: u32| c.get(i as usize).map(|p| p.y).unwrap_or(0.0);
        FaceFeatures {
            outer_lips: pts(c, &loops::OUTER_LIPS),
            inner_lips: pts(c, &loops::INNER_LIPS),
            brows: [pts(c, &loops::RIGHT_BROW), pts(c, &loops::LEFT_BROW)],
            upper_lids: [
                lid(33, &loops::RIGHT_UPPER_LID, 133),
                lid(263, &loops::LEFT_UPPER_LID, 362),
            ],
            lower_lids: [
                lid(33, &loops::RIGHT_LOWER_LID, 133),
                lid(263, &loops::LEFT_LOWER_LID, 362),
            ],
            nostrils: [
                mean3(c, &loops::RIGHT_NOSTRIL),
                mean3(c, &loops::LEFT_NOSTRIL),
            ],
            cheeks: [mean3(c, &[50, 123]), mean3(c, &[280, 352])],
            lid_tops: [y(159), y(386)],
            brow_ys: [y(105), y(334)],
            top_y: y(loops::FOREHEAD),
        }
    }
}

struct Painter<'a> {
    id: &'a Identity,
    brow: Rgb,
    seed: u64,
}

impl Painter<'_> {
    fn skin(&self, p: Vec3) -> Rgb {
        let s = self.id.skin_rgb;
        let low = fbm(p * 25.0, 3, self.seed) - 0.5;
        let hue = value_noise(p * 40.0, self.seed + 7) - 0.5;
        let fine = fbm(p * 700.0, 2, self.seed + 13) - 0.5;
        let pores = smoothstep(0.72, 0.9, value_noise(p * 2200.0, self.seed + 21));
        let d = self.id.skin_detail;
        let k = 1.0 + 0.16 * low + d * 0.16 * fine - d * 0.10 * pores;
        [
            (s[0] * (k + 0.05 * hue)).clamp(0.0, 1.0),
            (s[1] * k).clamp(0.0, 1.0),
            (s[2] * (k - 0.04 * hue)).clamp(0.0, 1.0),
        ]
    }

    fn hair(&self, p: Vec3) -> Rgb {
        // Strands: noise stretched along the head's vertical direction.
        let strands = value_noise(
            Vec3::new(p.x * 2500.0, p.y * 150.0, p.z * 2500.0),
            self.seed + 31,
        );
        let clumps = fbm(p * 60.0, 2, self.seed + 37);
        mul(self.id.hair_rgb, 0.6 + 0.5 * strands + 0.3 * (clumps - 0.5))
    }

    /// Hair coverage on the skull: above a hairline that drops from the forehead to the nape, raised
    /// over the ears.
    fn hair_cover(&self, p: Vec3, scale: f32) -> f32 {
        let s = scale;
        let front_y = (0.072 + 0.03 * self.id.hairline) * s;
        let mut h = -0.06 * s + (front_y + 0.06 * s) * smoothstep(-0.11 * s, 0.0, p.z);
        let side =
            smoothstep(0.05 * s, 0.07 * s, p.x.abs()) * smoothstep(-0.12 * s, -0.07 * s, p.z);
        h += (0.035 * s - h).max(0.0) * side;
        let jitter = (value_noise(p * 300.0, self.seed + 41) - 0.5) * 0.006 * s;
        smoothstep(h - 0.002 * s, h + 0.003 * s, p.y + jitter)
    }

    fn face(&self, p: Vec3, f: &FaceFeatures) -> Rgb {
        let q = Vec2::new(p.x, p.y);
        let mut c = self.skin(p);
        // Cheeks: a little redder.
        for ch in f.cheeks {
            let w = gauss((p - ch).length(), 0.02) * 0.35;
            c = mix(c, [c[0] * 1.05, c[1] * 0.86, c[2] * 0.86], w);
        }
        // Eyes: shadowed sockets, dark lash lines on the upper lids, lighter on the lower.
        for e in 0..2 {
            let up = polyline_distance(q, &f.upper_lids[e]);
            let low = polyline_distance(q, &f.lower_lids[e]);
            let band = smoothstep(f.lid_tops[e] - 0.004, f.lid_tops[e] + 0.002, p.y)
                * (1.0 - smoothstep(f.lid_tops[e] + 0.006, f.brow_ys[e], p.y));
            let near_eye = gauss(up.min(low), 0.01);
            c = mul(c, 1.0 - 0.18 * band * near_eye - 0.08 * near_eye);
            let lash = [0.012, 0.010, 0.009];
            c = mix(c, lash, smoothstep(0.0013, 0.0005, up));
            c = mix(c, mul(c, 0.45), smoothstep(0.0012, 0.0004, low));
            // Brows: the brow colour with hair streaks inside the brow outline.
            let sd = polygon_signed_distance(q, &f.brows[e]);
            let streak = value_noise(Vec3::new(p.x * 300.0, p.y * 3000.0, 0.0), self.seed + 51);
            let a = smoothstep(0.0015, -0.0015, sd) * (0.75 + 0.25 * streak);
            c = mix(c, mul(self.brow, 0.7 + 0.6 * streak), a);
        }
        // Nostrils.
        for n in f.nostrils {
            let d = ((p - n) * Vec3::new(1.0, 1.6, 1.0)).length();
            c = mix(c, mul(c, 0.12), smoothstep(0.0042, 0.0022, d));
        }
        // Lips, with a dark line where they meet.
        let sd = polygon_signed_distance(q, &f.outer_lips);
        let lip = mul(
            self.id.lip_rgb,
            0.92 + 0.16 * value_noise(Vec3::new(p.x * 900.0, p.y * 250.0, 0.0), self.seed + 61),
        );
        c = mix(c, lip, smoothstep(0.0009, -0.0009, sd));
        let si = polygon_signed_distance(q, &f.inner_lips).abs();
        c = mix(c, mul(self.id.lip_rgb, 0.3), smoothstep(0.0012, 0.0003, si));
        // Hair over a low forehead.
        let hairline_y = f.top_y - 0.012 + 0.03 * self.id.hairline + 0.01 * (p.x / 0.05).powi(2);
        let jitter = (value_noise(p * 300.0, self.seed + 41) - 0.5) * 0.004;
        let cover = smoothstep(hairline_y - 0.002, hairline_y + 0.003, p.y + jitter);
        mix(c, self.hair(p), cover)
    }

    fn eye(&self, theta: f32, phi: f32) -> Rgb {
        let r = parts::EYEBALL_RADIUS_M;
        let iris = (parts::IRIS_RADIUS_M / r).asin();
        let pupil = (parts::PUPIL_RADIUS_M / r).asin();
        if theta < pupil {
            return [0.01, 0.01, 0.012];
        }
        if theta < iris {
            let t = (theta - pupil) / (iris - pupil);
            let fibres = value_noise(Vec3::new(phi * 20.0, t * 3.0, 0.0), self.seed + 71);
            let limbus = smoothstep(0.75, 1.0, t);
            let inner = smoothstep(0.25, 0.0, t);
            let base = mul(self.id.iris_rgb, 0.75 + 0.5 * fibres);
            return mix(
                mix(base, mul(self.id.iris_rgb, 1.3), 0.3 * inner),
                mul(self.id.iris_rgb, 0.25),
                limbus,
            );
        }
        let sclera = [0.78, 0.74, 0.70];
        // Reddish towards the corners, greyer towards the back.
        let back = smoothstep(0.6, 1.6, theta);
        mix(sclera, [0.55, 0.35, 0.32], 0.5 * back)
    }
}

fn texel_uv(i: u32, j: u32, size: u32) -> Vec2 {
    Vec2::new(
        (i as f32 + 0.5) / size as f32,
        (j as f32 + 0.5) / size as f32,
    )
}

/// Paints the atlas. `canonical` are the 468 canonical (unshaped) face vertices with their canonical
/// `face_uvs` and `face_triangles`; `head` gives the skull grid.
pub fn paint(
    size: u32,
    canonical: &[Vec3],
    face_uvs: &[Vec2],
    face_triangles: &[[u32; 3]],
    head: &HeadMesh,
    identity: &Identity,
) -> Vec<Rgb> {
    let n = size as usize;
    let mut tex = vec![identity.skin_rgb; n * n];
    let skin_l = luma(identity.skin_rgb);
    let brow_l = luma(identity.brow_rgb).max(1e-4);
    // Brows must stay clearly darker than the skin, even for blond hair on dark skin.
    let brow = if brow_l > 0.45 * skin_l {
        mul(identity.brow_rgb, 0.45 * skin_l / brow_l)
    } else {
        identity.brow_rgb
    };
    let painter = Painter {
        id: identity,
        brow,
        seed: identity.seed.wrapping_mul(0x2545_F491_4F6C_DD1D),
    };
    let features = FaceFeatures::new(canonical);
    let scale = identity.scale;

    // Face: rasterise the canonical triangles in atlas space, painting the surface point under each texel.
    let face_px = (parts::FACE_UV_SCALE * size as f32).ceil() as usize;
    let mut covered = vec![false; face_px * face_px];
    for t in face_triangles {
        let ids = t.map(|i| i as usize);
        if ids
            .iter()
            .any(|&i| i >= canonical.len() || i >= face_uvs.len())
        {
            continue;
        }
        let uv = ids.map(|i| face_uvs[i] * parts::FACE_UV_SCALE * size as f32);
        let (lo, hi) = (uv[0].min(uv[1]).min(uv[2]), uv[0].max(uv[1]).max(uv[2]));
        let area = (uv[1] - uv[0]).perp_dot(uv[2] - uv[0]);
        if area.abs() < 1e-12 {
            continue;
        }
        let x0 = (lo.x.floor().max(0.0) as usize).min(face_px);
        let y0 = (lo.y.floor().max(0.0) as usize).min(face_px);
        let x1 = (hi.x.ceil().max(0.0) as usize).min(face_px);
        let y1 = (hi.y.ceil().max(0.0) as usize).min(face_px);
        for y in y0..y1 {
            for x in x0..x1 {
                let q = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let w1 = (q - uv[0]).perp_dot(uv[2] - uv[0]) / area;
                let w2 = (uv[1] - uv[0]).perp_dot(q - uv[0]) / area;
                let w0 = 1.0 - w1 - w2;
                // A little slack so texels on shared edges are painted.
                if w0 < -0.02 || w1 < -0.02 || w2 < -0.02 {
                    continue;
                }
                let p = canonical[ids[0]] * w0 + canonical[ids[1]] * w1 + canonical[ids[2]] * w2;
                tex[y * n + x] = painter.face(p, &features);
                covered[y * face_px + x] = true;
            }
        }
    }
    // Texels of the face square outside every triangle: plain skin (only reached by bilinear bleed).
    for y in 0..face_px.min(n) {
        for x in 0..face_px.min(n) {
            if !covered[y * face_px + x] {
                let uv = texel_uv(x as u32, y as u32, size);
                tex[y * n + x] = painter.skin(Vec3::new(uv.x, uv.y, 0.0) * 0.2);
            }
        }
    }

    // Skull strip: texel → (column, ring) → rest position on the skull grid.
    let rings = head.skull_grid.len();
    let cols = head.skull_grid.first().map(|r| r.len()).unwrap_or(0);
    for j in 0..n {
        for i in 0..n {
            let uv = texel_uv(i as u32, j as u32, size);
            if uv.x < parts::FACE_UV_SCALE && uv.y >= parts::FACE_UV_SCALE && rings > 0 && cols > 1
            {
                let fu = ((uv.x - parts::SKULL_U[0]) / (parts::SKULL_U[1] - parts::SKULL_U[0]))
                    .clamp(0.0, 1.0)
                    * (cols - 1) as f32;
                let fv = ((uv.y - parts::SKULL_V[0]) / (parts::SKULL_V[1] - parts::SKULL_V[0]))
                    .clamp(0.0, 1.0)
                    * rings as f32;
                let (c0, r0) = (
                    (fu.floor() as usize).min(cols - 2),
                    (fv.floor() as usize).min(rings - 1),
                );
                let (tu, tv) = (fu - c0 as f32, fv - r0 as f32);
                let row = |r: usize, c: usize| {
                    if r >= rings {
                        head.skull_pole
                    } else {
                        head.skull_grid[r][c]
                    }
                };
                let a = row(r0, c0).lerp(row(r0, c0 + 1), tu);
                let b = row(r0 + 1, c0).lerp(row(r0 + 1, c0 + 1), tu);
                let p = a.lerp(b, tv);
                let skin = mul(painter.skin(p), 0.97);
                tex[j * n + i] = mix(skin, painter.hair(p), painter.hair_cover(p, scale));
            } else if uv.x >= parts::FACE_UV_SCALE {
                tex[j * n + i] = column_colour(&painter, uv);
            }
        }
    }
    tex
}

/// The right column: eye disc, mouth bands, socket, ear and neck colours.
fn column_colour(painter: &Painter<'_>, uv: Vec2) -> Rgb {
    let id = painter.id;
    let d = uv - parts::EYE_DISC_CENTRE;
    if uv.y < 0.25 {
        let theta = (d.length() / parts::EYE_DISC_RADIUS).min(1.0) * std::f32::consts::PI;
        return painter.eye(theta, d.y.atan2(d.x));
    }
    if uv.y < 0.5 {
        // Mouth cavity bands along the ring direction: inner lip, teeth, gums/tongue, dark throat.
        let t =
            ((uv.y - parts::MOUTH_V[0]) / (parts::MOUTH_V[1] - parts::MOUTH_V[0])).clamp(0.0, 1.0);
        let inner_lip = mul(id.lip_rgb, 0.55);
        // Teeth only away from the mouth corners.
        let mid =
            ((uv.x - parts::MOUTH_U[0]) / (parts::MOUTH_U[1] - parts::MOUTH_U[0])).clamp(0.0, 1.0);
        let teeth = mix(
            [0.10, 0.03, 0.03],
            [0.72, 0.68, 0.58],
            smoothstep(0.35, 0.6, mid),
        );
        let gum = [0.20, 0.04, 0.04];
        let throat = [0.015, 0.004, 0.004];
        return if t < 0.2 {
            mix(inner_lip, teeth, smoothstep(0.12, 0.2, t))
        } else if t < 0.4 {
            mix(teeth, gum, smoothstep(0.36, 0.42, t))
        } else {
            mix(gum, throat, smoothstep(0.45, 0.7, t))
        };
    }
    if uv.y < 0.62 {
        // Eye socket (seen only at the eye corners): pink conjunctiva darkening inwards.
        let t = ((uv.y - parts::SOCKET_V[0]) / (parts::SOCKET_V[1] - parts::SOCKET_V[0]))
            .clamp(0.0, 1.0);
        return mix(
            mul(mix(id.skin_rgb, [0.6, 0.25, 0.25], 0.5), 0.7),
            [0.08, 0.02, 0.02],
            t,
        );
    }
    if uv.y < 0.75 {
        let s = id.skin_rgb;
        return [s[0] * 0.95, s[1] * 0.85, s[2] * 0.85];
    }
    let t = ((uv.y - parts::NECK_V[0]) / (parts::NECK_V[1] - parts::NECK_V[0])).clamp(0.0, 1.0);
    mul(id.skin_rgb, 0.92 - 0.1 * t)
}
