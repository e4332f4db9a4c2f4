//! What the synthetic sensor sees: the posed actor plus a static room (back wall with a poster, floor,
//! a side wall), as one triangle list in the colour camera frame (OpenCV axes, metres), with per-triangle
//! materials and per-vertex UVs and normals for shading.

use glam::{Vec2, Vec3};

use super::rng::{hash, unit};
use crate::frame::ActorFrame;

/// Which albedo a triangle samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Material {
    /// The actor's own texture.
    Head,
    Wall,
    Floor,
    Poster,
}

/// A linear-RGB albedo texture, rows top first, sampled with wrap-around (v = 0 is the top row).
#[derive(Debug, Clone, PartialEq)]
pub struct LinearTexture {
    pub width: u32,
    pub height: u32,
    pub texels: Vec<[f32; 3]>,
}

/// Bilinear sample of a row-major linear-RGB image with wrap-around; black for an empty image.
pub fn sample_bilinear(texels: &[[f32; 3]], width: u32, height: u32, uv: Vec2) -> Vec3 {
    if width == 0
        || height == 0
        || !uv.is_finite()
        || texels.len() < width as usize * height as usize
    {
        return Vec3::ZERO;
    }
    let (w, h) = (width as i64, height as i64);
    let x = uv.x * width as f32 - 0.5;
    let y = uv.y * height as f32 - 0.5;
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let (x0, y0) = (x0 as i64, y0 as i64);
    let at = |xi: i64, yi: i64| {
        let i = (yi.rem_euclid(h) * w + xi.rem_euclid(w)) as usize;
        Vec3::from(texels.get(i).copied().unwrap_or([0.0; 3]))
    };
    let top = at(x0, y0).lerp(at(x0 + 1, y0), fx);
    let bottom = at(x0, y0 + 1).lerp(at(x0 + 1, y0 + 1), fx);
    top.lerp(bottom, fy)
}

impl LinearTexture {
    pub fn sample(&self, uv: Vec2) -> Vec3 {
        sample_bilinear(&self.texels, self.width, self.height, uv)
    }
}

/// Where the room is, in the colour camera frame (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoomLayout {
    /// Distance of the back wall along the optical axis.
    pub wall_z_m: f32,
    /// Height of the floor below the camera (OpenCV y points down, so the floor is at y = +this).
    pub floor_y_m: f32,
    /// The side wall at x = −this.
    pub side_wall_x_m: f32,
}

impl RoomLayout {
    /// A room drawn from a seed: back wall 2.1–2.7 m away (1.2–2 m behind a head at 0.6–0.9 m).
    pub fn from_seed(seed: u64) -> RoomLayout {
        RoomLayout {
            wall_z_m: 2.1 + 0.6 * unit(&[seed, 1]) as f32,
            floor_y_m: 1.1 + 0.3 * unit(&[seed, 2]) as f32,
            side_wall_x_m: 1.4 + 0.5 * unit(&[seed, 3]) as f32,
        }
    }
}

/// Smooth value noise on a wrapped lattice of `period` cells, in [0, 1].
fn value_noise(seed: u64, x: f32, y: f32, period: i64) -> f32 {
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let (sx, sy) = (fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy));
    let lattice = |i: i64, j: i64| {
        unit(&[
            seed,
            i.rem_euclid(period) as u64,
            j.rem_euclid(period) as u64,
        ]) as f32
    };
    let (i, j) = (x0 as i64, y0 as i64);
    let top = lattice(i, j) + (lattice(i + 1, j) - lattice(i, j)) * sx;
    let bottom = lattice(i, j + 1) + (lattice(i + 1, j + 1) - lattice(i, j + 1)) * sx;
    top + (bottom - top) * sy
}

/// A tileable texture: base colour modulated by a few octaves of value noise (plaster, wood grain).
fn noise_texture(seed: u64, size: u32, base: Vec3, contrast: f32, stretch: Vec2) -> LinearTexture {
    let mut texels = Vec::with_capacity((size * size) as usize);
    for y in 0..size {
        for x in 0..size {
            let (u, v) = (x as f32 / size as f32, y as f32 / size as f32);
            let mut n = 0.0;
            let mut amplitude = 0.5;
            for octave in 0..4u32 {
                let cells = 4i64 << octave;
                let p = cells as f32;
                n += amplitude
                    * value_noise(
                        seed + u64::from(octave),
                        u * p * stretch.x,
                        v * p * stretch.y,
                        cells,
                    );
                amplitude *= 0.5;
            }
            let k = 1.0 + contrast * (2.0 * n / 0.9375 - 1.0);
            texels.push((base * k).clamp(Vec3::ZERO, Vec3::ONE).to_array());
        }
    }
    LinearTexture {
        width: size,
        height: size,
        texels,
    }
}

/// A poster: a few flat colour blocks and a dark frame (gives the colour image strong, known edges).
fn poster_texture(seed: u64, size: u32) -> LinearTexture {
    let palette = [
        Vec3::new(0.60, 0.12, 0.08),
        Vec3::new(0.10, 0.25, 0.55),
        Vec3::new(0.75, 0.62, 0.15),
        Vec3::new(0.12, 0.40, 0.18),
        Vec3::new(0.80, 0.78, 0.72),
    ];
    let split_x = 0.3 + 0.4 * unit(&[seed, 10]) as f32;
    let split_y = 0.3 + 0.4 * unit(&[seed, 11]) as f32;
    let pick = |k: u64| palette[(hash(&[seed, k]) % palette.len() as u64) as usize];
    let quads = [pick(1), pick(2), pick(3), pick(4)];
    let mut texels = Vec::with_capacity((size * size) as usize);
    for y in 0..size {
        for x in 0..size {
            let (u, v) = (
                (x as f32 + 0.5) / size as f32,
                (y as f32 + 0.5) / size as f32,
            );
            let border = !(0.04..=0.96).contains(&u) || !(0.04..=0.96).contains(&v);
            let c = if border {
                Vec3::splat(0.04)
            } else {
                quads[usize::from(u > split_x) + 2 * usize::from(v > split_y)]
            };
            texels.push(c.to_array());
        }
    }
    LinearTexture {
        width: size,
        height: size,
        texels,
    }
}

/// The static part of the scene, built once.
#[derive(Debug, Clone)]
pub struct Room {
    pub layout: RoomLayout,
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub uvs: Vec<Vec2>,
    pub triangles: Vec<[u32; 3]>,
    pub materials: Vec<Material>,
    pub wall: LinearTexture,
    pub floor: LinearTexture,
    pub poster: LinearTexture,
}

impl Room {
    pub fn new(seed: u64) -> Room {
        let layout = RoomLayout::from_seed(seed);
        let mut room = Room {
            layout,
            positions: Vec::new(),
            normals: Vec::new(),
            uvs: Vec::new(),
            triangles: Vec::new(),
            materials: Vec::new(),
            wall: noise_texture(
                hash(&[seed, 20]),
                256,
                Vec3::new(0.55, 0.53, 0.48),
                0.18,
                Vec2::ONE,
            ),
            floor: noise_texture(
                hash(&[seed, 21]),
                256,
                Vec3::new(0.42, 0.28, 0.16),
                0.35,
                Vec2::new(0.25, 2.0),
            ),
            poster: poster_texture(hash(&[seed, 22]), 128),
        };
        let (z, fy, sx) = (layout.wall_z_m, layout.floor_y_m, layout.side_wall_x_m);
        // High enough that the depth camera (tilted ~6° further down, strongly distorted) never looks past it.
        let ceiling = -4.0;
        let right = 4.0;
        // Back wall, facing the camera (normal −z). UVs tile once per metre.
        room.add_grid(
            Vec3::new(-sx, ceiling, z),
            Vec3::new(right + sx, 0.0, 0.0),
            Vec3::new(0.0, fy - ceiling, 0.0),
            1.0,
            Material::Wall,
        );
        // Floor, facing up (normal −y), from the camera plane to the wall.
        room.add_grid(
            Vec3::new(-sx, fy, 0.2),
            Vec3::new(0.0, 0.0, z - 0.2),
            Vec3::new(right + sx, 0.0, 0.0),
            1.0,
            Material::Floor,
        );
        // Side wall at x = −sx, facing +x.
        room.add_grid(
            Vec3::new(-sx, ceiling, 0.2),
            Vec3::new(0.0, fy - ceiling, 0.0),
            Vec3::new(0.0, 0.0, z - 0.2),
            1.0,
            Material::Wall,
        );
        // A poster 15 mm proud of the wall, up and to the right of the optical axis.
        let poster_corner = Vec3::new(0.25 + 0.2 * unit(&[seed, 30]) as f32, -0.75, z - 0.015);
        room.add_grid(
            poster_corner,
            Vec3::new(0.55, 0.0, 0.0),
            Vec3::new(0.0, 0.75, 0.0),
            0.0,
            Material::Poster,
        );
        room
    }

    /// A planar grid spanning `origin + s·a + t·b`, s, t ∈ [0, 1], subdivided so no triangle spans more than
    /// ~0.5 m (keeps near-plane clipping and perspective interpolation well conditioned). `uv_per_m` 0 maps
    /// the grid once onto [0, 1]². The normal is the side facing the camera (the frame's origin), whatever
    /// the winding: the renderer does not cull, so winding only matters for that choice.
    fn add_grid(&mut self, origin: Vec3, a: Vec3, b: Vec3, uv_per_m: f32, material: Material) {
        let (na, nb) = (
            ((a.length() / 0.5).ceil() as u32).max(1),
            ((b.length() / 0.5).ceil() as u32).max(1),
        );
        let mut normal = a.cross(b).normalize_or_zero();
        if normal.dot(-(origin + 0.5 * (a + b))) < 0.0 {
            normal = -normal;
        }
        let base = self.positions.len() as u32;
        for j in 0..=nb {
            for i in 0..=na {
                let (s, t) = (i as f32 / na as f32, j as f32 / nb as f32);
                self.positions.push(origin + s * a + t * b);
                self.normals.push(normal);
                self.uvs.push(if uv_per_m > 0.0 {
                    Vec2::new(s * a.length() * uv_per_m, t * b.length() * uv_per_m)
                } else {
                    Vec2::new(s, t)
                });
            }
        }
        let row = na + 1;
        for j in 0..nb {
            for i in 0..na {
                let v = base + j * row + i;
                self.triangles.push([v, v + 1, v + row + 1]);
                self.triangles.push([v, v + row + 1, v + row]);
                self.materials.push(material);
                self.materials.push(material);
            }
        }
    }
}

/// One frame's scene: the actor (first, `head_triangles` triangles) followed by the room.
#[derive(Debug, Clone, Default)]
pub struct Scene {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub uvs: Vec<Vec2>,
    pub triangles: Vec<[u32; 3]>,
    pub head_vertices: usize,
    pub head_triangles: usize,
}

impl Scene {
    /// Rebuilds the scene for `frame` (buffers are reused between frames). Triangles of the actor that
    /// index past its vertex list are dropped rather than trusted.
    pub fn rebuild(&mut self, frame: &ActorFrame, room: &Room) {
        self.positions.clear();
        self.normals.clear();
        self.uvs.clear();
        self.triangles.clear();
        let n = frame.positions.len();
        self.positions
            .extend(frame.positions.iter().map(|&p| frame.to_camera(p)));
        self.uvs
            .extend((0..n).map(|i| frame.uvs.get(i).copied().unwrap_or(Vec2::ZERO)));
        self.triangles.extend(
            frame
                .triangles
                .iter()
                .copied()
                .filter(|t| t.iter().all(|&k| (k as usize) < n)),
        );
        // Area-weighted vertex normals; counter-clockwise winding seen from outside gives outward normals.
        self.normals.resize(n, Vec3::ZERO);
        for t in &self.triangles {
            let [a, b, c] = t.map(|k| self.positions[k as usize]);
            let face = (b - a).cross(c - a);
            for &k in t {
                self.normals[k as usize] += face;
            }
        }
        for normal in &mut self.normals {
            *normal = normal.normalize_or_zero();
        }
        self.head_vertices = n;
        self.head_triangles = self.triangles.len();
        let offset = n as u32;
        self.positions.extend_from_slice(&room.positions);
        self.normals.extend_from_slice(&room.normals);
        self.uvs.extend_from_slice(&room.uvs);
        self.triangles
            .extend(room.triangles.iter().map(|t| t.map(|k| k + offset)));
    }

    /// The material of triangle `t`.
    pub fn material(&self, t: usize, room: &Room) -> Material {
        if t < self.head_triangles {
            Material::Head
        } else {
            room.materials
                .get(t - self.head_triangles)
                .copied()
                .unwrap_or(Material::Wall)
        }
    }
}

/// Albedo of a surface point.
pub fn albedo(material: Material, uv: Vec2, frame: &ActorFrame, room: &Room) -> Vec3 {
    match material {
        Material::Head => {
            sample_bilinear(&frame.texture, frame.texture_size, frame.texture_size, uv)
        }
        _ => room_albedo(material, uv, room),
    }
}

/// Albedo of a point of the room (which needs no frame); black for [`Material::Head`].
pub fn room_albedo(material: Material, uv: Vec2, room: &Room) -> Vec3 {
    match material {
        Material::Head => Vec3::ZERO,
        Material::Wall => room.wall.sample(uv),
        Material::Floor => room.floor.sample(uv),
        Material::Poster => room.poster.sample(uv),
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may abort on unexpected failures
mod tests {
    use super::*;

    #[test]
    fn bilinear_sampling_hits_texel_centres_and_interpolates() {
        let texels = vec![[0.0; 3], [1.0; 3], [0.5; 3], [0.25; 3]];
        // Texel (1, 0) centre is at uv (0.75, 0.25).
        assert_eq!(
            sample_bilinear(&texels, 2, 2, Vec2::new(0.75, 0.25)),
            Vec3::ONE
        );
        // Halfway between texels (0,0) and (1,0).
        let mid = sample_bilinear(&texels, 2, 2, Vec2::new(0.5, 0.25));
        assert!((mid - Vec3::splat(0.5)).length() < 1e-6);
        // Wraps: uv (1.25, 0.25) is texel (0, 0)'s centre.
        assert!(sample_bilinear(&texels, 2, 2, Vec2::new(1.25, 0.25)).length() < 1e-6);
        assert_eq!(
            sample_bilinear(&texels, 3, 3, Vec2::ZERO),
            Vec3::ZERO,
            "short buffer is not trusted"
        );
    }

    #[test]
    fn room_faces_the_camera() {
        let room = Room::new(5);
        assert_eq!(room.triangles.len(), room.materials.len());
        for (t, m) in room.triangles.iter().zip(&room.materials) {
            let [a, b, c] = t.map(|k| room.positions[k as usize]);
            let centre = (a + b + c) / 3.0;
            let n = room.normals[t[0] as usize];
            assert!(n.dot(-centre) > 0.0, "{m:?} normal {n} at {centre}");
        }
        let z = room.layout.wall_z_m;
        assert!((2.1..2.7).contains(&z));
        assert!(room
            .wall
            .texels
            .iter()
            .all(|c| c.iter().all(|v| (0.0..=1.0).contains(v))));
    }
}
