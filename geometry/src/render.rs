//! A software RGBD rasteriser: z-buffer, per-pixel triangle id and barycentrics, perspective-correct
//! interpolation, Lambert shading with a bilinear texture or vertex colours.
//!
//! Rasterisation runs in fixed point (8 sub-pixel bits) with exact integer edge functions and a
//! consistent tie rule (an edge owns the samples exactly on it iff its screen direction (dx, dy) has
//! dy > 0, or dy = 0 and dx < 0). Two triangles sharing an edge traverse it in opposite directions,
//! so every sample on it belongs to exactly one of them: no cracks, no double hits. Samples are pixel
//! centres. Triangles are clipped against the near plane and a guard band (|NDC x|, |NDC y| ≤ 4) in
//! clip space; pixels beyond the far plane are dropped.
//!
//! Output per pixel: `depth` = view depth (distance along the camera's −Z, camera units; **0 for
//! background**, the RGB-D sensor convention); `triangle` = index into the mesh's triangle list
//! (`u32::MAX` for background); `bary` = barycentric weights of the triangle's three corners (in
//! `triangles[t]` order) at the pixel centre, perspective-correct, so `Σ bary_k · P_k` is the 3-D
//! surface point seen through the pixel centre.
//!
//! Shading (a deferred pass over the pixels): albedo = texture(uv) × vertex colour when a texture and
//! UVs exist, else vertex colour, else grey 0.7; colour = albedo · (ambient + (1 − ambient)·max(0, n·l))
//! with the normal flipped towards the camera (two-sided) and l a fixed direction in camera space.
//! Values are written as they are (no colour-space conversion).

use std::path::Path;

use glam::{Mat3, Vec2, Vec3, Vec4};

use crate::camera::Camera;
use crate::mesh::AvatarMesh;
use crate::texture::Texture;

/// Borrowed geometry to render. `normals`, `uvs` and `colors` may be empty; otherwise one per
/// position. Without normals each triangle is shaded flat.
#[derive(Debug, Clone, Copy)]
pub struct RenderMesh<'a> {
    pub positions: &'a [Vec3],
    pub normals: &'a [Vec3],
    pub uvs: &'a [Vec2],
    pub colors: &'a [[f32; 3]],
    pub triangles: &'a [[u32; 3]],
    pub texture: Option<&'a Texture>,
}

impl<'a> RenderMesh<'a> {
    /// The avatar's render mesh in its rest pose.
    pub fn from_avatar(avatar: &'a AvatarMesh) -> RenderMesh<'a> {
        RenderMesh {
            positions: &avatar.render_positions,
            normals: &avatar.render_normals,
            uvs: &avatar.render_uvs,
            colors: &avatar.vertex_colors,
            triangles: &avatar.render_triangles,
            texture: avatar.base_color.as_ref(),
        }
    }

    /// The same mesh with other positions and normals (a deformed frame, see
    /// [`AvatarMesh::pose_render`]).
    pub fn with_pose(self, positions: &'a [Vec3], normals: &'a [Vec3]) -> RenderMesh<'a> {
        RenderMesh {
            positions,
            normals,
            ..self
        }
    }
}

/// Shading and culling settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderSettings {
    /// Fraction of the albedo lit regardless of orientation.
    pub ambient: f32,
    /// Direction towards the light in camera space (x right, y up, z towards the viewer).
    pub light_in_camera: Vec3,
    /// Skip triangles whose corners appear clockwise on screen (back-facing for counter-clockwise
    /// front faces). Off by default so open meshes seen from behind still render.
    pub cull_back_faces: bool,
    pub background: [u8; 3],
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            ambient: 0.25,
            light_in_camera: Vec3::new(0.3, 0.4, 1.0).normalize(),
            cull_back_faces: false,
            background: [0, 0, 0],
        }
    }
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RenderError {
    #[error("render mesh {what} has {got} entries, expected 0 or {expected} (one per position)")]
    AttributeLength {
        what: &'static str,
        got: usize,
        expected: usize,
    },
    #[error("render triangle {triangle} uses vertex {index}, but there are only {vertex_count} positions")]
    IndexOutOfRange {
        triangle: usize,
        index: u32,
        vertex_count: usize,
    },
}

#[derive(Debug, thiserror::Error)]
pub enum PngError {
    #[error("{path}: {source}")]
    Write {
        path: String,
        source: image::ImageError,
    },
}

/// One rendered frame (row-major, row 0 at the top). See the module doc for the per-pixel meaning.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RenderOutput {
    pub width: u32,
    pub height: u32,
    pub color: Vec<[u8; 3]>,
    pub depth: Vec<f32>,
    pub triangle: Vec<u32>,
    pub bary: Vec<[f32; 3]>,
}

/// Triangle id of background pixels.
pub const BACKGROUND: u32 = u32::MAX;

impl RenderOutput {
    pub fn new(width: u32, height: u32) -> RenderOutput {
        let mut out = RenderOutput::default();
        out.resize(width, height);
        out
    }

    /// Sets the size; allocates only when the pixel count grows.
    pub fn resize(&mut self, width: u32, height: u32) {
        let n = width as usize * height as usize;
        self.width = width;
        self.height = height;
        self.color.resize(n, [0; 3]);
        self.depth.resize(n, 0.0);
        self.triangle.resize(n, BACKGROUND);
        self.bary.resize(n, [0.0; 3]);
    }

    pub fn index(&self, x: u32, y: u32) -> usize {
        y as usize * self.width as usize + x as usize
    }

    pub fn foreground_pixels(&self) -> usize {
        self.triangle.iter().filter(|&&t| t != BACKGROUND).count()
    }

    pub fn write_color_png(&self, path: &Path) -> Result<(), PngError> {
        let bytes: Vec<u8> = self.color.iter().flatten().copied().collect();
        save_rgb(path, &bytes, self.width, self.height)
    }

    /// The depth map colourised: foreground depth range mapped near → bright yellow, far → dark
    /// purple; background black.
    pub fn write_depth_png(&self, path: &Path) -> Result<(), PngError> {
        let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
        for (&d, &t) in self.depth.iter().zip(&self.triangle) {
            if t != BACKGROUND {
                lo = lo.min(d);
                hi = hi.max(d);
            }
        }
        let span = (hi - lo).max(f32::MIN_POSITIVE);
        const STOPS: [[f32; 3]; 3] = [
            [40.0, 20.0, 90.0],
            [200.0, 60.0, 80.0],
            [255.0, 240.0, 150.0],
        ];
        let bytes: Vec<u8> = self
            .depth
            .iter()
            .zip(&self.triangle)
            .flat_map(|(&d, &t)| {
                if t == BACKGROUND {
                    return [0u8; 3];
                }
                let near = ((hi - d) / span).clamp(0.0, 1.0) * 2.0;
                let (k, f) = if near >= 1.0 {
                    (1, near - 1.0)
                } else {
                    (0, near)
                };
                let c = Vec3::from(STOPS[k]).lerp(Vec3::from(STOPS[k + 1]), f);
                [c.x as u8, c.y as u8, c.z as u8]
            })
            .collect();
        save_rgb(path, &bytes, self.width, self.height)
    }
}

fn save_rgb(path: &Path, bytes: &[u8], width: u32, height: u32) -> Result<(), PngError> {
    image::save_buffer_with_format(
        path,
        bytes,
        width,
        height,
        image::ExtendedColorType::Rgb8,
        image::ImageFormat::Png,
    )
    .map_err(|source| PngError::Write {
        path: path.display().to_string(),
        source,
    })
}

/// Renders into a new output buffer.
pub fn render(
    mesh: &RenderMesh<'_>,
    camera: &Camera,
    settings: &RenderSettings,
) -> Result<RenderOutput, RenderError> {
    let mut out = RenderOutput::new(camera.width, camera.height);
    render_into(mesh, camera, settings, &mut out)?;
    Ok(out)
}

const SUB_BITS: u32 = 8;
const SUB: f32 = (1 << SUB_BITS) as f32;
const GUARD: f32 = 4.0;
/// Clip polygons never exceed 3 + 5 planes vertices.
const MAX_POLY: usize = 9;

#[derive(Clone, Copy, Default)]
struct ClipVertex {
    clip: Vec4,
    /// Barycentrics in the original triangle.
    bary: Vec3,
}

/// Signed distances to the clip planes (inside ≥ 0): near, ±x guard band, ±y guard band.
fn plane_distance(v: Vec4, plane: usize) -> f32 {
    match plane {
        0 => v.z + v.w,
        1 => GUARD * v.w - v.x,
        2 => GUARD * v.w + v.x,
        3 => GUARD * v.w - v.y,
        _ => GUARD * v.w + v.y,
    }
}

/// Sutherland–Hodgman against one plane, fixed-size buffers (no allocation).
fn clip_polygon(input: &[ClipVertex], plane: usize, output: &mut [ClipVertex; MAX_POLY]) -> usize {
    let mut n = 0;
    for i in 0..input.len() {
        let a = input[i];
        let b = input[(i + 1) % input.len()];
        let (da, db) = (plane_distance(a.clip, plane), plane_distance(b.clip, plane));
        if da >= 0.0 && n < MAX_POLY {
            output[n] = a;
            n += 1;
        }
        if (da >= 0.0) != (db >= 0.0) && n < MAX_POLY {
            let t = da / (da - db);
            output[n] = ClipVertex {
                clip: a.clip.lerp(b.clip, t),
                bary: a.bary.lerp(b.bary, t),
            };
            n += 1;
        }
    }
    n
}

/// A screen-space vertex in fixed point, with 1/w and original barycentrics over w.
#[derive(Clone, Copy)]
struct ScreenVertex {
    x: i64,
    y: i64,
    inv_w: f32,
    bary: Vec3,
}

struct Target<'o> {
    width: i64,
    height: i64,
    far: f32,
    depth: &'o mut [f32],
    triangle: &'o mut [u32],
    bary: &'o mut [[f32; 3]],
}

/// Rasterises one screen triangle with the fixed-point edge functions and tie rule.
fn raster_triangle(v: [ScreenVertex; 3], id: u32, cull_back_faces: bool, t: &mut Target<'_>) {
    let edge = |a: &ScreenVertex, b: &ScreenVertex, px: i64, py: i64| {
        (b.x - a.x) * (py - a.y) - (b.y - a.y) * (px - a.x)
    };
    let area = edge(&v[0], &v[1], v[2].x, v[2].y);
    if area == 0 {
        return;
    }
    // Pixel y runs down, so a triangle counter-clockwise on screen as seen by the viewer has area < 0.
    if cull_back_faces && area > 0 {
        return;
    }
    let v = if area < 0 { [v[0], v[2], v[1]] } else { v };
    let area = area.abs();
    let half = 1i64 << (SUB_BITS - 1);
    let one = 1i64 << SUB_BITS;
    let min_x = v.iter().map(|p| p.x).min().unwrap_or(0);
    let max_x = v.iter().map(|p| p.x).max().unwrap_or(0);
    let min_y = v.iter().map(|p| p.y).min().unwrap_or(0);
    let max_y = v.iter().map(|p| p.y).max().unwrap_or(0);
    // First/last pixel whose centre (i·one + half) lies inside [min, max].
    let x0 = ((min_x - half + one - 1).div_euclid(one)).max(0);
    let x1 = ((max_x - half).div_euclid(one)).min(t.width - 1);
    let y0 = ((min_y - half + one - 1).div_euclid(one)).max(0);
    let y1 = ((max_y - half).div_euclid(one)).min(t.height - 1);
    if x0 > x1 || y0 > y1 {
        return;
    }
    // Edge k is opposite vertex k: (v1→v2), (v2→v0), (v0→v1).
    let edges = [(v[1], v[2]), (v[2], v[0]), (v[0], v[1])];
    let mut bias = [0i64; 3];
    let mut step_x = [0i64; 3];
    let mut step_y = [0i64; 3];
    let mut row = [0i64; 3];
    let (sx, sy) = (x0 * one + half, y0 * one + half);
    for k in 0..3 {
        let (a, b) = (edges[k].0, edges[k].1);
        let (dx, dy) = (b.x - a.x, b.y - a.y);
        let owns = dy > 0 || (dy == 0 && dx < 0);
        bias[k] = if owns { 0 } else { -1 };
        step_x[k] = -dy * one;
        step_y[k] = dx * one;
        row[k] = edge(&a, &b, sx, sy);
    }
    let inv_area = 1.0 / area as f32;
    let w = [v[0].inv_w, v[1].inv_w, v[2].inv_w];
    let bw = [
        v[0].bary * v[0].inv_w,
        v[1].bary * v[1].inv_w,
        v[2].bary * v[2].inv_w,
    ];
    for py in y0..=y1 {
        let mut e = row;
        let base = (py * t.width) as usize;
        for px in x0..=x1 {
            if e[0] + bias[0] >= 0 && e[1] + bias[1] >= 0 && e[2] + bias[2] >= 0 {
                let l = [
                    e[0] as f32 * inv_area,
                    e[1] as f32 * inv_area,
                    e[2] as f32 * inv_area,
                ];
                let s = l[0] * w[0] + l[1] * w[1] + l[2] * w[2];
                let depth = 1.0 / s;
                let i = base + px as usize;
                if depth < t.depth[i] && depth <= t.far {
                    t.depth[i] = depth;
                    t.triangle[i] = id;
                    let b = (l[0] * bw[0] + l[1] * bw[1] + l[2] * bw[2]) * depth;
                    t.bary[i] = b.to_array();
                }
            }
            for k in 0..3 {
                e[k] += step_x[k];
            }
        }
        for k in 0..3 {
            row[k] += step_y[k];
        }
    }
}

/// Renders into `out` (resized to the camera's viewport; no allocation when it already has that
/// size). On error `out` is left partly written.
pub fn render_into(
    mesh: &RenderMesh<'_>,
    camera: &Camera,
    settings: &RenderSettings,
    out: &mut RenderOutput,
) -> Result<(), RenderError> {
    let n = mesh.positions.len();
    for (what, got) in [
        ("normals", mesh.normals.len()),
        ("uvs", mesh.uvs.len()),
        ("colours", mesh.colors.len()),
    ] {
        if got != 0 && got != n {
            return Err(RenderError::AttributeLength {
                what,
                got,
                expected: n,
            });
        }
    }
    out.resize(camera.width, camera.height);
    out.depth.fill(f32::INFINITY);
    out.triangle.fill(BACKGROUND);
    let clip_from_world = camera.clip_from_world();
    let (width, height) = (camera.width as f32, camera.height as f32);
    let mut target = Target {
        width: i64::from(camera.width),
        height: i64::from(camera.height),
        far: camera.far,
        depth: &mut out.depth,
        triangle: &mut out.triangle,
        bary: &mut out.bary,
    };
    let to_screen = |c: &ClipVertex| {
        let inv_w = 1.0 / c.clip.w;
        let ndc_x = c.clip.x * inv_w;
        let ndc_y = c.clip.y * inv_w;
        let px = (ndc_x + 1.0) * 0.5 * width;
        let py = (1.0 - ndc_y) * 0.5 * height;
        ScreenVertex {
            x: (px * SUB).round() as i64,
            y: (py * SUB).round() as i64,
            inv_w,
            bary: c.bary,
        }
    };
    let corners = [Vec3::X, Vec3::Y, Vec3::Z];
    for (ti, tri) in mesh.triangles.iter().enumerate() {
        let mut cv = [ClipVertex::default(); 3];
        for k in 0..3 {
            let p = *mesh
                .positions
                .get(tri[k] as usize)
                .ok_or(RenderError::IndexOutOfRange {
                    triangle: ti,
                    index: tri[k],
                    vertex_count: n,
                })?;
            cv[k] = ClipVertex {
                clip: clip_from_world * p.extend(1.0),
                bary: corners[k],
            };
        }
        let mut all_inside = true;
        let mut rejected = false;
        for plane in 0..5 {
            let d = cv.map(|c| plane_distance(c.clip, plane));
            if d.iter().all(|&x| x < 0.0) {
                rejected = true;
                break;
            }
            all_inside &= d.iter().all(|&x| x >= 0.0);
        }
        if rejected || cv.iter().any(|c| !c.clip.is_finite()) {
            continue;
        }
        if all_inside {
            raster_triangle(
                cv.map(|c| to_screen(&c)),
                ti as u32,
                settings.cull_back_faces,
                &mut target,
            );
            continue;
        }
        let mut a = [ClipVertex::default(); MAX_POLY];
        let mut b = [ClipVertex::default(); MAX_POLY];
        a[..3].copy_from_slice(&cv);
        let mut count = 3;
        for plane in 0..5 {
            count = clip_polygon(&a[..count], plane, &mut b);
            std::mem::swap(&mut a, &mut b);
            if count < 3 {
                break;
            }
        }
        if count < 3 {
            continue;
        }
        let first = to_screen(&a[0]);
        for k in 1..count - 1 {
            raster_triangle(
                [first, to_screen(&a[k]), to_screen(&a[k + 1])],
                ti as u32,
                settings.cull_back_faces,
                &mut target,
            );
        }
    }
    shade(mesh, camera, settings, out);
    Ok(())
}

fn shade(
    mesh: &RenderMesh<'_>,
    camera: &Camera,
    settings: &RenderSettings,
    out: &mut RenderOutput,
) {
    let rotation = Mat3::from_mat4(camera.camera_from_world);
    let light = settings.light_in_camera.normalize_or_zero();
    let textured = mesh.texture.filter(|_| !mesh.uvs.is_empty());
    let grey = Vec3::splat(0.7);
    for i in 0..out.triangle.len() {
        let t = out.triangle[i];
        let Some(tri) = mesh.triangles.get(t as usize) else {
            out.depth[i] = 0.0;
            out.bary[i] = [0.0; 3];
            out.color[i] = settings.background;
            continue;
        };
        let b = Vec3::from(out.bary[i]);
        let [i0, i1, i2] = tri.map(|k| k as usize);
        let p = [mesh.positions[i0], mesh.positions[i1], mesh.positions[i2]];
        let normal_world = if mesh.normals.is_empty() {
            (p[1] - p[0]).cross(p[2] - p[0])
        } else {
            mesh.normals[i0] * b.x + mesh.normals[i1] * b.y + mesh.normals[i2] * b.z
        };
        let mut normal = (rotation * normal_world).normalize_or_zero();
        let point = camera
            .camera_from_world
            .transform_point3(p[0] * b.x + p[1] * b.y + p[2] * b.z);
        if normal.dot(-point) < 0.0 {
            normal = -normal;
        }
        let lambert = normal.dot(light).max(0.0);
        let vertex_color = if mesh.colors.is_empty() {
            None
        } else {
            Some(
                Vec3::from(mesh.colors[i0]) * b.x
                    + Vec3::from(mesh.colors[i1]) * b.y
                    + Vec3::from(mesh.colors[i2]) * b.z,
            )
        };
        let albedo = match (textured, vertex_color) {
            (Some(tex), vc) => {
                let uv = mesh.uvs[i0] * b.x + mesh.uvs[i1] * b.y + mesh.uvs[i2] * b.z;
                tex.sample_bilinear(uv) * vc.unwrap_or(Vec3::ONE)
            }
            (None, Some(vc)) => vc,
            (None, None) => grey,
        };
        let c = albedo * (settings.ambient + (1.0 - settings.ambient) * lambert) * 255.0;
        out.color[i] = [
            c.x.clamp(0.0, 255.0) as u8,
            c.y.clamp(0.0, 255.0) as u8,
            c.z.clamp(0.0, 255.0) as u8,
        ];
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may abort on unexpected failures
mod tests {
    use super::*;
    use glam::Mat4;

    /// Camera at the origin looking down −Z, focal 100 px, 64×64, principal point at the centre.
    fn camera() -> Camera {
        Camera::from_intrinsics(100.0, 100.0, 32.0, 32.0, 64, 64, 0.1, 100.0, Mat4::IDENTITY)
            .unwrap()
    }

    fn mesh<'a>(p: &'a [Vec3], t: &'a [[u32; 3]]) -> RenderMesh<'a> {
        RenderMesh {
            positions: p,
            normals: &[],
            uvs: &[],
            colors: &[],
            triangles: t,
            texture: None,
        }
    }

    #[test]
    fn square_at_known_depth_covers_exact_pixels() {
        // A square x, y ∈ [−0.4, 0.4] at z = −4: projects to u = 100·x/4 + 32 ∈ [22, 42] — exactly on
        // pixel boundaries, so pixels 22..=41 in x and y (20×20 = 400) have their centres inside.
        let p = [
            Vec3::new(-0.4, -0.4, -4.0),
            Vec3::new(0.4, -0.4, -4.0),
            Vec3::new(0.4, 0.4, -4.0),
            Vec3::new(-0.4, 0.4, -4.0),
        ];
        let t = [[0, 1, 2], [0, 2, 3]];
        let out = render(&mesh(&p, &t), &camera(), &RenderSettings::default()).unwrap();
        assert_eq!(out.foreground_pixels(), 400);
        for y in 0..64 {
            for x in 0..64 {
                let i = out.index(x, y);
                let inside = (22..42).contains(&x) && (22..42).contains(&y);
                assert_eq!(out.triangle[i] != BACKGROUND, inside, "pixel {x},{y}");
                if inside {
                    assert!((out.depth[i] - 4.0).abs() < 1e-5);
                } else {
                    assert_eq!(out.depth[i], 0.0);
                }
            }
        }
    }

    #[test]
    fn tilted_triangle_depth_is_perspective_correct() {
        // The plane z = −4 − 0.5·x, i.e. d = 4 + 0.5·x. Along the ray of pixel column centre u,
        // x = a·d with a = (u − 32)/100, so d = 4 / (1 − 0.5·a).
        let p = [
            Vec3::new(-1.0, -1.0, -3.5),
            Vec3::new(1.0, -1.0, -4.5),
            Vec3::new(0.0, 1.0, -4.0),
        ];
        let t = [[0, 1, 2]];
        let out = render(&mesh(&p, &t), &camera(), &RenderSettings::default()).unwrap();
        let cam = camera();
        let mut checked = 0;
        for y in 0..64u32 {
            for x in 0..64u32 {
                let i = out.index(x, y);
                if out.triangle[i] == BACKGROUND {
                    continue;
                }
                let a = (x as f32 + 0.5 - 32.0) / 100.0;
                let expect = 4.0 / (1.0 - 0.5 * a);
                assert!(
                    (out.depth[i] - expect).abs() < 1e-4,
                    "{x},{y}: {} vs {expect}",
                    out.depth[i]
                );
                // Barycentrics reconstruct the surface point seen through the pixel centre.
                let b = out.bary[i];
                let q = p[0] * b[0] + p[1] * b[1] + p[2] * b[2];
                let ray = cam.unproject(Vec2::new(x as f32 + 0.5, y as f32 + 0.5), expect);
                assert!((q - ray).length() < 1e-4, "{q} vs {ray}");
                checked += 1;
            }
        }
        assert!(checked > 100);
    }

    #[test]
    fn shared_edges_have_no_cracks_or_double_hits() {
        // A convex heptagon triangulated two ways (a fan around an interior point, and a fan from a
        // ring vertex). Both cover exactly the polygon, so a crack or a gap along any interior edge
        // in either triangulation would make the coverages differ.
        let c = Vec3::new(0.005, 0.005, -1.0);
        let ring: Vec<Vec3> = (0..7)
            .map(|k| {
                let a = k as f32 / 7.0 * std::f32::consts::TAU;
                Vec3::new(0.2 * a.cos() + 0.005, 0.2 * a.sin() + 0.005, -1.0)
            })
            .collect();
        let mut p = vec![c];
        p.extend(&ring);
        let fan: Vec<[u32; 3]> = (0..7).map(|k| [0, 1 + k, 1 + (k + 1) % 7]).collect();
        let other: Vec<[u32; 3]> = (1..6).map(|k| [1, 1 + k, 2 + k]).collect();
        let cam = camera();
        let a = render(&mesh(&p, &fan), &cam, &RenderSettings::default()).unwrap();
        let b = render(&mesh(&p, &other), &cam, &RenderSettings::default()).unwrap();
        assert_eq!(a.foreground_pixels(), b.foreground_pixels());
        assert!(a.foreground_pixels() > 1000);
        let coverage: Vec<bool> = a.triangle.iter().map(|&t| t != BACKGROUND).collect();
        let coverage_b: Vec<bool> = b.triangle.iter().map(|&t| t != BACKGROUND).collect();
        assert_eq!(coverage, coverage_b);
    }

    #[test]
    fn near_plane_clipping_keeps_the_visible_part() {
        // A floor triangle reaching behind the camera: only the part in front (z < −0.1) is drawn and
        // its depth at every pixel matches the plane y = −1: d = 100/(v − 32) for pixel row centre v.
        let p = [
            Vec3::new(-5.0, -1.0, 5.0),
            Vec3::new(5.0, -1.0, 5.0),
            Vec3::new(0.0, -1.0, -50.0),
        ];
        let t = [[0, 1, 2]];
        let out = render(&mesh(&p, &t), &camera(), &RenderSettings::default()).unwrap();
        assert!(out.foreground_pixels() > 100);
        for y in 0..64u32 {
            for x in 0..64u32 {
                let i = out.index(x, y);
                if out.triangle[i] != BACKGROUND {
                    let expect = 100.0 / (y as f32 + 0.5 - 32.0);
                    assert!((out.depth[i] - expect).abs() < 1e-3 * expect, "{x},{y}");
                }
            }
        }
    }

    #[test]
    fn culling_and_z_order() {
        // Two overlapping squares; the nearer one wins. Counter-clockwise as seen from the camera.
        let sq = |z: f32, s: f32| {
            [
                Vec3::new(-s, -s, z),
                Vec3::new(s, -s, z),
                Vec3::new(s, s, z),
                Vec3::new(-s, s, z),
            ]
        };
        let mut p = sq(-5.0, 1.0).to_vec();
        p.extend(sq(-3.0, 0.2));
        let t = [[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]];
        let out = render(&mesh(&p, &t), &camera(), &RenderSettings::default()).unwrap();
        let centre = out.index(32, 32);
        assert!(out.triangle[centre] >= 2);
        assert!((out.depth[centre] - 3.0).abs() < 1e-5);
        let settings = RenderSettings {
            cull_back_faces: true,
            ..Default::default()
        };
        assert_eq!(
            render(&mesh(&p, &t), &camera(), &settings)
                .unwrap()
                .foreground_pixels(),
            out.foreground_pixels()
        );
        let flipped: Vec<[u32; 3]> = t.iter().map(|t| [t[0], t[2], t[1]]).collect();
        assert_eq!(
            render(&mesh(&p, &flipped), &camera(), &settings)
                .unwrap()
                .foreground_pixels(),
            0
        );
    }

    #[test]
    fn texture_and_lighting() {
        // A square facing the camera with a one-colour texture: colour = texel·(ambient + (1−ambient)·l_z).
        let p = [
            Vec3::new(-1.0, -1.0, -4.0),
            Vec3::new(1.0, -1.0, -4.0),
            Vec3::new(1.0, 1.0, -4.0),
            Vec3::new(-1.0, 1.0, -4.0),
        ];
        let uv = [Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y];
        let n = [Vec3::Z; 4];
        let t = [[0, 1, 2], [0, 2, 3]];
        let tex = Texture::new(1, 1, vec![[200, 100, 50]]).unwrap();
        let m = RenderMesh {
            positions: &p,
            normals: &n,
            uvs: &uv,
            colors: &[],
            triangles: &t,
            texture: Some(&tex),
        };
        let s = RenderSettings {
            ambient: 0.2,
            light_in_camera: Vec3::new(0.0, 0.6, 0.8),
            ..Default::default()
        };
        let out = render(&m, &camera(), &s).unwrap();
        let k = 0.2 + 0.8 * 0.8;
        let c = out.color[out.index(32, 32)];
        assert_eq!(c, [(200.0 * k) as u8, (100.0 * k) as u8, (50.0 * k) as u8]);
        assert_eq!(out.color[0], [0, 0, 0]);
    }

    #[test]
    fn bad_meshes_are_errors() {
        let p = [Vec3::ZERO; 3];
        assert!(matches!(
            render(
                &mesh(&p, &[[0, 1, 3]]),
                &camera(),
                &RenderSettings::default()
            ),
            Err(RenderError::IndexOutOfRange { index: 3, .. })
        ));
        let m = RenderMesh {
            normals: &[Vec3::Z],
            ..mesh(&p, &[])
        };
        assert!(render(&m, &camera(), &RenderSettings::default()).is_err());
    }
}
