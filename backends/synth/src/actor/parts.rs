//! The head mesh around the canonical face, and the UV atlas.
//!
//! Vertices 0..468 are the (identity-shaped) canonical face; the triangles that MediaPipe's mesh spans
//! across the eye and mouth openings are dropped, so those openings are holes. Around them:
//! - the skull: rings from a copy of the face oval back over an ellipsoid to a pole at the occiput;
//! - the mouth cavity: a bag hanging from a copy of the inner lip loop (teeth band, then dark);
//! - eye sockets: cups hanging from copies of the lid loops, inside the eyeballs;
//! - eyeballs (spheres turned by the gaze), ears (ellipsoids), a neck (capped elliptic cylinder).
//!
//! Each added part starts with a ring that copies face vertices ([`VertexRule::Copy`]) so it can have its
//! own UVs; welded by position, face + skull + cavity + sockets form one closed, consistently oriented
//! surface. Triangles are counter-clockwise seen from outside.
//!
//! Atlas (u right, v down, as the canonical UVs): the face uses its canonical UVs scaled by
//! [`FACE_UV_SCALE`] into the top-left square; the strip below holds the skull; the right column holds
//! the eye disc, the mouth bands, the socket, ear and neck colours.

use std::collections::HashMap;

use glam::{Vec2, Vec3};

use super::loops;

pub const FACE_UV_SCALE: f32 = 0.75;
/// Skull strip: u across the 37 columns, v from the oval ring to the pole.
pub const SKULL_U: [f32; 2] = [0.005, 0.745];
pub const SKULL_V: [f32; 2] = [0.765, 0.995];
/// Eye disc: θ (angle from the gaze axis) = π · (distance from the centre / radius).
pub const EYE_DISC_CENTRE: Vec2 = Vec2::new(0.875, 0.125);
pub const EYE_DISC_RADIUS: f32 = 0.115;
/// Right-column bands (u = [`COLUMN_U`]): v ranges.
pub const COLUMN_U: f32 = 0.875;
pub const MOUTH_V: [f32; 2] = [0.27, 0.48];
/// Mouth u: the mouth corners at the first value, mid-lip at the second (teeth show mid-lip only).
pub const MOUTH_U: [f32; 2] = [0.765, 0.985];
pub const SOCKET_V: [f32; 2] = [0.52, 0.60];
pub const EAR_V: f32 = 0.68;
pub const NECK_V: [f32; 2] = [0.77, 0.98];

/// Skull rings after the oval copy (the pole follows).
pub const SKULL_RINGS: usize = 13;
/// Eyeball radius at scale 1 (adult ≈ 12 mm) and iris radius (≈ 5.8 mm).
pub const EYEBALL_RADIUS_M: f32 = 0.0122;
pub const IRIS_RADIUS_M: f32 = 0.0058;
pub const PUPIL_RADIUS_M: f32 = 0.0020;

/// Mouth cavity rings after the lip copy: (shrink towards the mouth centre, depth behind the lips, m).
const MOUTH_RINGS: [(f32, f32); 4] = [(0.04, 0.003), (0.22, 0.005), (0.5, 0.016), (0.8, 0.03)];
const MOUTH_BACK_M: f32 = 0.03;
/// Socket rings after the lid copy: (fraction of the way from the lid to the eyeball centre, depth).
const SOCKET_RINGS: [(f32, f32); 2] = [(0.2, 0.001), (0.55, 0.002)];
/// Eyeball ring angles from the front pole, degrees (dense over the iris).
const EYE_RING_DEG: [f32; 15] = [
    4.0, 8.0, 12.0, 16.0, 20.0, 24.0, 28.0, 33.0, 42.0, 60.0, 80.0, 100.0, 125.0, 150.0, 170.0,
];
const EYE_COLUMNS: usize = 24;

/// How a vertex's position is computed each frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum VertexRule {
    /// Rest position moved by the expression fields and the jaw (face, skull, neck, ears).
    Skin,
    /// Same position as another (skin) vertex: a UV seam.
    Copy(u32),
    /// On the mouth cavity: the lip vertex moved `shrink` of the way to the mouth centre and `back_m`
    /// backwards (−Z).
    Cavity { lip: u32, shrink: f32, back_m: f32 },
    /// The bottom of the mouth cavity: the mouth centre, `back_m` backwards.
    MouthBack { back_m: f32 },
    /// On an eye socket: the lid vertex moved `shrink` of the way to the eyeball centre, then back.
    Socket {
        eye: usize,
        lid: u32,
        shrink: f32,
        back_m: f32,
    },
    /// The bottom of an eye socket, relative to the eyeball centre.
    SocketBack { eye: usize, offset: Vec3 },
    /// On an eyeball: centre + gaze rotation · `local` (the eye looks along local +Z).
    Eyeball { eye: usize, local: Vec3 },
}

/// What part of the head a vertex belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    Face,
    Skull,
    Mouth,
    Socket,
    Eyeball,
    Ear,
    Neck,
}

/// The head's topology, UVs and rest shape.
#[derive(Clone, Debug)]
pub struct HeadMesh {
    pub rest: Vec<Vec3>,
    pub uvs: Vec<Vec2>,
    pub triangles: Vec<[u32; 3]>,
    pub rules: Vec<VertexRule>,
    pub parts: Vec<Part>,
    /// Eyeball centres (0 = the subject's right eye, around landmarks 33..133) and radius, head frame.
    pub eye_centres: [Vec3; 2],
    pub eye_radius_m: f32,
    /// Rest positions of the skull grid, `[ring][column]` (ring 0 = the oval), and the pole, for painting.
    pub skull_grid: Vec<Vec<Vec3>>,
    pub skull_pole: Vec3,
}

struct Builder {
    rest: Vec<Vec3>,
    uvs: Vec<Vec2>,
    triangles: Vec<[u32; 3]>,
    rules: Vec<VertexRule>,
    parts: Vec<Part>,
}

impl Builder {
    fn add(&mut self, p: Vec3, uv: Vec2, rule: VertexRule, part: Part) -> u32 {
        self.rest.push(p);
        self.uvs.push(uv);
        self.rules.push(rule);
        self.parts.push(part);
        (self.rest.len() - 1) as u32
    }

    fn copy(&mut self, of: u32, uv: Vec2, part: Part) -> u32 {
        let p = self.rest[of as usize];
        self.add(p, uv, VertexRule::Copy(of), part)
    }
}

/// Quads between consecutive rings (each ring the same length), columns wrapping when `closed`.
fn grid(rings: &[Vec<u32>], closed: bool) -> Vec<[u32; 3]> {
    let mut tris = Vec::new();
    for pair in rings.windows(2) {
        let (r0, r1) = (&pair[0], &pair[1]);
        let n = r0.len();
        let cols = if closed { n } else { n - 1 };
        for j in 0..cols {
            let j1 = (j + 1) % n;
            tris.push([r0[j], r0[j1], r1[j1]]);
            tris.push([r0[j], r1[j1], r1[j]]);
        }
    }
    tris
}

/// Triangles from a closed ring to a pole, oriented like [`grid`] with the pole as the next ring.
fn fan_to(ring: &[u32], pole: u32) -> Vec<[u32; 3]> {
    let n = ring.len();
    (0..n).map(|j| [ring[j], ring[(j + 1) % n], pole]).collect()
}

/// Triangles from a pole to a closed ring, oriented like [`grid`] with the pole as the previous ring.
fn fan_from(pole: u32, ring: &[u32]) -> Vec<[u32; 3]> {
    let n = ring.len();
    (0..n).map(|j| [pole, ring[(j + 1) % n], ring[j]]).collect()
}

fn flip(tris: &mut [[u32; 3]]) {
    for t in tris {
        t.swap(1, 2);
    }
}

/// Orients a closed convex-ish part outwards from `centre` (majority vote of its triangles).
fn orient_outwards(tris: &mut [[u32; 3]], rest: &[Vec3], centre: Vec3) {
    let score: f32 = tris
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| rest[i as usize]);
            (b - a)
                .cross(c - a)
                .dot((a + b + c) / 3.0 - centre)
                .signum()
        })
        .sum();
    if score < 0.0 {
        flip(tris);
    }
}

/// Orients a part attached to the face along a copied ring so that the shared edge runs opposite to
/// the face's direction (a consistently oriented closed surface). `copy_of` maps copies to face vertices.
fn orient_against_face(
    tris: &mut [[u32; 3]],
    face_edges: &HashMap<(u32, u32), ()>,
    copy_of: &HashMap<u32, u32>,
) {
    for t in tris.iter() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if let (Some(&fa), Some(&fb)) = (copy_of.get(&a), copy_of.get(&b)) {
                if face_edges.contains_key(&(fa, fb)) {
                    flip(tris);
                    return;
                }
                if face_edges.contains_key(&(fb, fa)) {
                    return;
                }
            }
        }
    }
}

/// An ellipsoid (UV sphere) of `rings` × `columns` with poles along ±Y, skin rule, constant UV.
fn ellipsoid(
    b: &mut Builder,
    centre: Vec3,
    radii: Vec3,
    rings: usize,
    columns: usize,
    uv: Vec2,
    part: Part,
) -> Vec<[u32; 3]> {
    let top = b.add(centre + Vec3::Y * radii.y, uv, VertexRule::Skin, part);
    let mut ring_ids = Vec::new();
    for k in 1..rings {
        let theta = std::f32::consts::PI * k as f32 / rings as f32;
        let ring: Vec<u32> = (0..columns)
            .map(|j| {
                let phi = std::f32::consts::TAU * j as f32 / columns as f32;
                let d = Vec3::new(
                    theta.sin() * phi.cos(),
                    theta.cos(),
                    theta.sin() * phi.sin(),
                );
                b.add(centre + d * radii, uv, VertexRule::Skin, part)
            })
            .collect();
        ring_ids.push(ring);
    }
    let bottom = b.add(centre - Vec3::Y * radii.y, uv, VertexRule::Skin, part);
    let mut tris = fan_from(top, &ring_ids[0]);
    tris.extend(grid(&ring_ids, true));
    tris.extend(fan_to(&ring_ids[ring_ids.len() - 1], bottom));
    orient_outwards(&mut tris, &b.rest, centre);
    tris
}

fn slerp(a: Vec3, b: Vec3, t: f32) -> Vec3 {
    let cos = a.dot(b).clamp(-1.0, 1.0);
    let angle = cos.acos();
    if angle < 1e-5 {
        return a;
    }
    ((a * ((1.0 - t) * angle).sin() + b * (t * angle).sin()) / angle.sin()).normalize()
}

fn lerp_v(range: [f32; 2], t: f32) -> f32 {
    range[0] + (range[1] - range[0]) * t
}

/// Where an eyeball sits behind a lid loop: centred on the loop in x and y, pushed back so the lid
/// margin lies on the sphere on average.
fn eye_centre(face: &[Vec3], lid_loop: &[u32], radius: f32) -> Vec3 {
    let pts: Vec<Vec3> = lid_loop.iter().map(|&i| face[i as usize]).collect();
    let mid = pts.iter().copied().sum::<Vec3>() / pts.len() as f32;
    let depths: Vec<f32> = pts
        .iter()
        .filter_map(|p| {
            let r2 = (p.x - mid.x).powi(2) + (p.y - mid.y).powi(2);
            (r2 < radius * radius).then(|| p.z - (radius * radius - r2).sqrt())
        })
        .collect();
    let z = if depths.is_empty() {
        mid.z - radius
    } else {
        depths.iter().sum::<f32>() / depths.len() as f32
    };
    // A little further back so the lids rest on the eye rather than inside it.
    Vec3::new(mid.x, mid.y, z - 0.0008 * radius / EYEBALL_RADIUS_M)
}

/// Builds the head around `face` (the 468 shaped face vertices) with the canonical `uvs` and
/// `triangles`; `scale` is the identity's head scale (sizes the eyes).
pub fn build_head(
    face: &[Vec3],
    face_uvs: &[Vec2],
    face_triangles: &[[u32; 3]],
    scale: f32,
) -> HeadMesh {
    let mut b = Builder {
        rest: Vec::new(),
        uvs: Vec::new(),
        triangles: Vec::new(),
        rules: Vec::new(),
        parts: Vec::new(),
    };
    for (p, uv) in face.iter().zip(face_uvs) {
        b.add(*p, *uv * FACE_UV_SCALE, VertexRule::Skin, Part::Face);
    }
    // The face without the triangles spanning the eye and mouth openings.
    let in_all = |t: &[u32; 3], set: &[u32]| t.iter().all(|i| set.contains(i));
    for t in face_triangles {
        if in_all(t, &loops::RIGHT_EYE_LOOP)
            || in_all(t, &loops::LEFT_EYE_LOOP)
            || in_all(t, &loops::INNER_LIPS)
        {
            continue;
        }
        b.triangles.push(*t);
    }
    let face_edges: HashMap<(u32, u32), ()> = b
        .triangles
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .map(|e| (e, ()))
        .collect();
    let at = |i: u32| face[i as usize];

    // Skull: the cranium as an ellipsoid sized from the face, rings slerped from each oval point's
    // direction towards a pole at the back.
    let s = scale;
    let centre = Vec3::new(0.0, 0.03 * s, -0.04 * s);
    let mut radii = Vec3::new(
        0.5 * (at(loops::LEFT_TRAGUS).x - at(loops::RIGHT_TRAGUS).x)
            .abs()
            .max(0.06 * s)
            * 1.01,
        0.105 * s,
        0.095 * s,
    );
    radii.x = radii.x.max(0.07 * s);
    let back_dir = Vec3::new(0.0, 0.15, -1.0).normalize();
    let mut copy_of = HashMap::new();
    let columns = loops::FACE_OVAL.len();
    let mut skull_rings: Vec<Vec<u32>> = Vec::new();
    let mut skull_grid: Vec<Vec<Vec3>> = Vec::new();
    for k in 0..SKULL_RINGS {
        let t = k as f32 / SKULL_RINGS as f32;
        let v = lerp_v(SKULL_V, t);
        let mut ring = Vec::new();
        let mut ring_pos = Vec::new();
        for j in 0..=columns {
            let o = loops::FACE_OVAL[j % columns];
            let u = lerp_v(SKULL_U, j as f32 / columns as f32);
            let id = if k == 0 {
                let id = b.copy(o, Vec2::new(u, v), Part::Skull);
                copy_of.insert(id, o);
                id
            } else if j == columns {
                b.copy(ring[0], Vec2::new(u, v), Part::Skull)
            } else {
                let op = at(o);
                let d = ((op - centre) / radii).normalize();
                let e = centre + slerp(d, back_dir, t) * radii;
                let p = op.lerp(e, super::field::smoothstep(0.0, 0.3, t));
                b.add(p, Vec2::new(u, v), VertexRule::Skin, Part::Skull)
            };
            ring_pos.push(b.rest[id as usize]);
            ring.push(id);
        }
        skull_rings.push(ring);
        skull_grid.push(ring_pos);
    }
    let pole_p = centre + back_dir * radii;
    let pole = b.add(
        pole_p,
        Vec2::new(0.5 * (SKULL_U[0] + SKULL_U[1]), SKULL_V[1]),
        VertexRule::Skin,
        Part::Skull,
    );
    let mut skull_tris = grid(&skull_rings, false);
    if let Some(last) = skull_rings.last() {
        // Open grid columns: fan over all but the seam-closing column pair.
        skull_tris.extend((0..last.len() - 1).map(|j| [last[j], last[j + 1], pole]));
    }
    orient_against_face(&mut skull_tris, &face_edges, &copy_of);
    b.triangles.extend(skull_tris);

    // Mouth cavity.
    let mut rings: Vec<Vec<u32>> = Vec::new();
    let n_rings = MOUTH_RINGS.len() + 1;
    let half = loops::INNER_LIPS.len() as f32 / 2.0;
    let mouth_u = |i: usize| {
        lerp_v(
            MOUTH_U,
            (std::f32::consts::PI * i as f32 / half).sin().abs(),
        )
    };
    let lip_ring: Vec<u32> = loops::INNER_LIPS
        .iter()
        .enumerate()
        .map(|(i, &l)| {
            let id = b.copy(l, Vec2::new(mouth_u(i), MOUTH_V[0]), Part::Mouth);
            copy_of.insert(id, l);
            id
        })
        .collect();
    rings.push(lip_ring);
    let mouth_centre =
        loops::INNER_LIPS.iter().map(|&l| at(l)).sum::<Vec3>() / loops::INNER_LIPS.len() as f32;
    for (k, &(shrink, back_m)) in MOUTH_RINGS.iter().enumerate() {
        let v = lerp_v(MOUTH_V, (k + 1) as f32 / n_rings as f32);
        let ring = loops::INNER_LIPS
            .iter()
            .enumerate()
            .map(|(i, &l)| {
                let p = at(l).lerp(mouth_centre, shrink) - Vec3::Z * back_m * s;
                b.add(
                    p,
                    Vec2::new(mouth_u(i), v),
                    VertexRule::Cavity {
                        lip: l,
                        shrink,
                        back_m: back_m * s,
                    },
                    Part::Mouth,
                )
            })
            .collect();
        rings.push(ring);
    }
    let back = b.add(
        mouth_centre - Vec3::Z * MOUTH_BACK_M * s,
        Vec2::new(COLUMN_U, MOUTH_V[1]),
        VertexRule::MouthBack {
            back_m: MOUTH_BACK_M * s,
        },
        Part::Mouth,
    );
    let mut mouth_tris = grid(&rings, true);
    mouth_tris.extend(fan_to(&rings[rings.len() - 1], back));
    orient_against_face(&mut mouth_tris, &face_edges, &copy_of);
    b.triangles.extend(mouth_tris);

    // Eyes: sockets (cups from the lid loops into the eyeball) and eyeballs.
    let eye_radius_m = EYEBALL_RADIUS_M * s;
    let eye_centres = [
        eye_centre(face, &loops::RIGHT_EYE_LOOP, eye_radius_m),
        eye_centre(face, &loops::LEFT_EYE_LOOP, eye_radius_m),
    ];
    for (eye, lid_loop) in [loops::RIGHT_EYE_LOOP, loops::LEFT_EYE_LOOP]
        .iter()
        .enumerate()
    {
        let c = eye_centres[eye];
        let mut rings: Vec<Vec<u32>> = vec![lid_loop
            .iter()
            .map(|&l| {
                let id = b.copy(l, Vec2::new(COLUMN_U, SOCKET_V[0]), Part::Socket);
                copy_of.insert(id, l);
                id
            })
            .collect()];
        for (k, &(shrink, back_m)) in SOCKET_RINGS.iter().enumerate() {
            let v = lerp_v(SOCKET_V, (k + 1) as f32 / (SOCKET_RINGS.len() + 1) as f32);
            rings.push(
                lid_loop
                    .iter()
                    .map(|&l| {
                        let p = at(l).lerp(c, shrink) - Vec3::Z * back_m * s;
                        b.add(
                            p,
                            Vec2::new(COLUMN_U, v),
                            VertexRule::Socket {
                                eye,
                                lid: l,
                                shrink,
                                back_m: back_m * s,
                            },
                            Part::Socket,
                        )
                    })
                    .collect(),
            );
        }
        let offset = -Vec3::Z * 0.5 * eye_radius_m;
        let bottom = b.add(
            c + offset,
            Vec2::new(COLUMN_U, SOCKET_V[1]),
            VertexRule::SocketBack { eye, offset },
            Part::Socket,
        );
        let mut tris = grid(&rings, true);
        tris.extend(fan_to(&rings[rings.len() - 1], bottom));
        orient_against_face(&mut tris, &face_edges, &copy_of);
        b.triangles.extend(tris);

        // Eyeball: a UV sphere with its pole on the gaze axis and a polar UV disc.
        let disc = |theta: f32, phi: f32| {
            EYE_DISC_CENTRE
                + Vec2::new(phi.cos(), phi.sin()) * EYE_DISC_RADIUS * (theta / std::f32::consts::PI)
        };
        let front_local = Vec3::Z * eye_radius_m;
        let front = b.add(
            c + front_local,
            EYE_DISC_CENTRE,
            VertexRule::Eyeball {
                eye,
                local: front_local,
            },
            Part::Eyeball,
        );
        let mut eye_rings = Vec::new();
        for deg in EYE_RING_DEG {
            let theta = deg.to_radians();
            let ring: Vec<u32> = (0..EYE_COLUMNS)
                .map(|j| {
                    let phi = std::f32::consts::TAU * j as f32 / EYE_COLUMNS as f32;
                    let local = Vec3::new(
                        theta.sin() * phi.cos(),
                        theta.sin() * phi.sin(),
                        theta.cos(),
                    ) * eye_radius_m;
                    b.add(
                        c + local,
                        disc(theta, phi),
                        VertexRule::Eyeball { eye, local },
                        Part::Eyeball,
                    )
                })
                .collect();
            eye_rings.push(ring);
        }
        let back_local = -Vec3::Z * eye_radius_m;
        let back = b.add(
            c + back_local,
            disc(std::f32::consts::PI * 0.999, 0.0),
            VertexRule::Eyeball {
                eye,
                local: back_local,
            },
            Part::Eyeball,
        );
        let mut tris = fan_from(front, &eye_rings[0]);
        tris.extend(grid(&eye_rings, true));
        tris.extend(fan_to(&eye_rings[eye_rings.len() - 1], back));
        orient_outwards(&mut tris, &b.rest, c);
        b.triangles.extend(tris);
    }

    // Ears: flattened ellipsoids half sunk into the skull just behind the face oval's tragus points.
    for tragus in [loops::RIGHT_TRAGUS, loops::LEFT_TRAGUS] {
        let t = at(tragus);
        let c = Vec3::new(
            t.x.signum() * (t.x.abs() + 0.002 * s),
            t.y - 0.004 * s,
            t.z - 0.026 * s,
        );
        let tris = ellipsoid(
            &mut b,
            c,
            Vec3::new(0.0075, 0.029, 0.015) * s,
            10,
            14,
            Vec2::new(COLUMN_U, EAR_V),
            Part::Ear,
        );
        b.triangles.extend(tris);
    }

    // Neck: an elliptic cylinder from inside the head down, capped at both ends.
    let neck_levels = [-0.02f32, -0.06, -0.10, -0.14, -0.18, -0.23];
    let neck_centre_z = -0.048 * s;
    let neck_radii = Vec2::new(0.052, 0.048) * s;
    let neck_columns = 24;
    let top = b.add(
        Vec3::new(0.0, neck_levels[0] * s, neck_centre_z),
        Vec2::new(COLUMN_U, NECK_V[0]),
        VertexRule::Skin,
        Part::Neck,
    );
    let mut neck_rings = Vec::new();
    for (k, &y) in neck_levels.iter().enumerate() {
        let v = lerp_v(NECK_V, k as f32 / (neck_levels.len() - 1) as f32);
        // Slightly forward-leaning, as a relaxed neck is.
        let z = neck_centre_z + (y - neck_levels[0]) * 0.15 * s;
        neck_rings.push(
            (0..neck_columns)
                .map(|j| {
                    let phi = std::f32::consts::TAU * j as f32 / neck_columns as f32;
                    let p = Vec3::new(
                        phi.cos() * neck_radii.x,
                        y * s,
                        z + phi.sin() * neck_radii.y,
                    );
                    b.add(p, Vec2::new(COLUMN_U, v), VertexRule::Skin, Part::Neck)
                })
                .collect::<Vec<u32>>(),
        );
    }
    let bottom_y = neck_levels[neck_levels.len() - 1] * s;
    let bottom = b.add(
        Vec3::new(
            0.0,
            bottom_y,
            neck_centre_z + (neck_levels[neck_levels.len() - 1] - neck_levels[0]) * 0.15 * s,
        ),
        Vec2::new(COLUMN_U, NECK_V[1]),
        VertexRule::Skin,
        Part::Neck,
    );
    let mut tris = fan_from(top, &neck_rings[0]);
    tris.extend(grid(&neck_rings, true));
    tris.extend(fan_to(&neck_rings[neck_rings.len() - 1], bottom));
    let neck_mid = Vec3::new(
        0.0,
        0.5 * (neck_levels[0] * s + bottom_y),
        neck_centre_z - 0.015 * s,
    );
    orient_outwards(&mut tris, &b.rest, neck_mid);
    b.triangles.extend(tris);

    HeadMesh {
        rest: b.rest,
        uvs: b.uvs,
        triangles: b.triangles,
        rules: b.rules,
        parts: b.parts,
        eye_centres,
        eye_radius_m,
        skull_grid,
        skull_pole: pole_p,
    }
}
