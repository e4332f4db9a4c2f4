//! The retarget oracle: deform an avatar with a known deformation, render rest and deformed with the rig's
//! camera, build the *true* animated frame from the renderer's correspondences, retarget it, and measure
//! the per-vertex error against the known deformed mesh (avatar units).
//!
//! True frame: for each pixel of the deformed render, its triangle id and barycentrics give the surface
//! point; the same barycentrics on the *rest* corners give that point's rest position, whose projection
//! in the rig's camera is the source pixel Φ(p). Background pixels have no correspondence; a network's
//! flow is smooth there, so the displacement Φ(p) − p is extended into the background from the nearest
//! foreground (breadth-first fill). Depth is the deformed render's view depth normalised with the rig's
//! range (clamped just inside (−1, 1] so surface never reads as background), background −1.
//!
//! Error: over the vertices visible in the rest front view (the source render: projection inside the
//! image and not behind the rendered surface by more than half a mean edge length, checked over the 3×3
//! pixels around it like the baker's controller test) — hidden vertices get no image evidence at all, so
//! the error there measures the weights' extrapolation, not the retarget. Reported: mean and max error,
//! the deformation's mean magnitude over the same vertices, and their ratio.

use std::collections::VecDeque;

use glam::{Quat, Vec2, Vec3};
use vfa_geometry::render::{render, RenderError, RenderMesh, RenderOutput, RenderSettings, BACKGROUND};
use vfa_geometry::mesh::MeshError;
use vfa_geometry::{AvatarMesh, TriMesh};

use super::config::RetargetConfig;
use super::retargeter::Retargeter;
use super::source_surface::SourceSurface;
use crate::avatar::sampling::facing_camera;
use crate::avatar::{bake_rig, BakeError, ControllerSet, Interpolation, Rig, RigParams, WeightMetric};
use crate::frames::{AnimatedFrame, MeshFrame};

/// Inner-lip rings of the MediaPipe canonical face, corner to corner (78 … 308).
pub const CANONICAL_UPPER_INNER_LIP: [u32; 11] = [78, 191, 80, 81, 82, 13, 312, 311, 310, 415, 308];
pub const CANONICAL_LOWER_INNER_LIP: [u32; 11] = [78, 95, 88, 178, 87, 14, 317, 402, 318, 324, 308];
/// Outer mouth corners of the canonical face.
pub const CANONICAL_MOUTH_CORNERS: [u32; 2] = [61, 291];

/// A known deformation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Deformation {
    /// Lower face rotated about a jaw axis (parallel to +X) by up to `angle_rad`, opening the mouth.
    JawOpen { angle_rad: f32 },
    /// Mouth corners pushed up and out by `amount` × head size, with a Gaussian falloff.
    Smile { amount: f32 },
    /// Rigid yaw (about +Y) of the whole head about the head centre.
    HeadTurn { yaw_rad: f32 },
}

impl Deformation {
    /// The three standard cases of the tests and `vfad bench retarget`.
    pub const STANDARD: [Deformation; 3] = [
        Deformation::JawOpen { angle_rad: 0.2 },
        Deformation::Smile { amount: 0.03 },
        Deformation::HeadTurn { yaw_rad: 0.17 },
    ];

    pub fn name(&self) -> &'static str {
        match self {
            Deformation::JawOpen { .. } => "jaw open",
            Deformation::Smile { .. } => "smile",
            Deformation::HeadTurn { .. } => "head turn",
        }
    }
}

/// Where the face's parts are, for the deformations.
#[derive(Debug, Clone, PartialEq)]
pub struct FaceLayout {
    /// Rest bounding-box diagonal: the scale of `Smile::amount` and of the error table.
    pub head_size: f32,
    /// Centre of the head turn.
    pub head_centre: Vec3,
    /// A point on the jaw axis (the axis is parallel to +X).
    pub jaw_pivot: Vec3,
    /// The mouth line as (x, y) points sorted by x: a vertex below it moves with the jaw.
    pub mouth_line: Vec<Vec2>,
    /// Half-width of the jaw weight's transition across the mouth line between the mouth corners, and
    /// beyond them (a wider band, so the cheeks stretch instead of tearing).
    pub band_inside: f32,
    pub band_outside: f32,
    pub mouth_corners: [Vec3; 2],
}

fn smoothstep(edge0: f32, edge1: f32, x: f32) -> f32 {
    let t = ((x - edge0) / (edge1 - edge0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

impl FaceLayout {
    /// Generic proportions of a front-facing (+Z) head: mouth a quarter of the height up from the chin,
    /// 40 % of the width wide; jaw axis 15 % of the height above the mouth and behind the head.
    pub fn from_mesh(positions: &[Vec3]) -> FaceLayout {
        let bbox = vfa_geometry::Aabb::from_points(positions);
        let (size, c) = (bbox.size(), bbox.center());
        let mouth_y = bbox.min.y + 0.25 * size.y;
        let half_width = 0.2 * size.x;
        // Corners on the surface: the front-most vertex near each nominal corner in (x, y).
        let corner = |x: f32| {
            let target = Vec2::new(x, mouth_y);
            positions
                .iter()
                .filter(|p| p.z >= c.z)
                .min_by(|a, b| {
                    let da = (Vec2::new(a.x, a.y) - target).length();
                    let db = (Vec2::new(b.x, b.y) - target).length();
                    da.total_cmp(&db)
                })
                .copied()
                .unwrap_or(Vec3::new(x, mouth_y, bbox.max.z))
        };
        FaceLayout {
            head_size: bbox.diagonal(),
            head_centre: c,
            jaw_pivot: Vec3::new(c.x, mouth_y + 0.15 * size.y, bbox.min.z - 0.3 * size.z),
            mouth_line: vec![Vec2::new(c.x - half_width, mouth_y), Vec2::new(c.x + half_width, mouth_y)],
            band_inside: 0.04 * size.y,
            band_outside: 0.1 * size.y,
            mouth_corners: [corner(c.x - half_width), corner(c.x + half_width)],
        }
    }

    /// The MediaPipe canonical face: the mouth line through the midpoints of the inner-lip ring pairs,
    /// corners at landmarks 61/291. `None` when the mesh has fewer than 468 vertices.
    pub fn canonical_face(positions: &[Vec3]) -> Option<FaceLayout> {
        if positions.len() < 468 {
            return None;
        }
        let mut layout = FaceLayout::from_mesh(positions);
        let p = |i: u32| positions[i as usize];
        let mut line: Vec<Vec2> = CANONICAL_UPPER_INNER_LIP
            .iter()
            .zip(&CANONICAL_LOWER_INNER_LIP)
            .map(|(&u, &l)| {
                let m = 0.5 * (p(u) + p(l));
                Vec2::new(m.x, m.y)
            })
            .collect();
        line.sort_by(|a, b| a.x.total_cmp(&b.x));
        let mouth_y = line.iter().map(|q| q.y).sum::<f32>() / line.len() as f32;
        let size = vfa_geometry::Aabb::from_points(positions).size();
        layout.jaw_pivot.y = mouth_y + 0.15 * size.y;
        // Upper and lower inner lip are 0.58 cm apart at the centre: a band narrower than half of that
        // keeps the upper lip still and moves the lower lip fully.
        let gap = (p(13) - p(14)).length();
        layout.band_inside = 0.4 * gap;
        layout.band_outside = 0.1 * size.y;
        layout.mouth_line = line;
        layout.mouth_corners = [p(CANONICAL_MOUTH_CORNERS[0]), p(CANONICAL_MOUTH_CORNERS[1])];
        Some(layout)
    }

    /// The mouth line's height at x (constant beyond its ends).
    fn mouth_y(&self, x: f32) -> f32 {
        let line = &self.mouth_line;
        let (Some(first), Some(last)) = (line.first(), line.last()) else { return 0.0 };
        if x <= first.x {
            return first.y;
        }
        if x >= last.x {
            return last.y;
        }
        for w in line.windows(2) {
            if x <= w[1].x {
                let t = if w[1].x > w[0].x { (x - w[0].x) / (w[1].x - w[0].x) } else { 0.0 };
                return w[0].y + t * (w[1].y - w[0].y);
            }
        }
        last.y
    }

    /// Jaw weight in [0, 1]: 1 below the mouth line, 0 above, smooth across the band.
    pub fn jaw_weight(&self, p: Vec3) -> f32 {
        let (Some(first), Some(last)) = (self.mouth_line.first(), self.mouth_line.last()) else { return 0.0 };
        let half_width = 0.5 * (last.x - first.x).max(f32::MIN_POSITIVE);
        let beyond = (first.x - p.x).max(p.x - last.x).max(0.0);
        let band = self.band_inside + (self.band_outside - self.band_inside) * smoothstep(0.0, half_width, beyond);
        let below = self.mouth_y(p.x) - p.y;
        smoothstep(-band, band, below)
    }

    /// The deformed positions.
    pub fn deform(&self, positions: &[Vec3], deformation: Deformation) -> Vec<Vec3> {
        match deformation {
            Deformation::JawOpen { angle_rad } => positions
                .iter()
                .map(|&p| {
                    let w = self.jaw_weight(p);
                    self.jaw_pivot + Quat::from_rotation_x(w * angle_rad) * (p - self.jaw_pivot)
                })
                .collect(),
            Deformation::Smile { amount } => {
                let width = (self.mouth_corners[1] - self.mouth_corners[0]).length().max(f32::MIN_POSITIVE);
                let sigma = 0.3 * width;
                let centre = 0.5 * (self.mouth_corners[0] + self.mouth_corners[1]);
                positions
                    .iter()
                    .map(|&p| {
                        let mut d = Vec3::ZERO;
                        for &c in &self.mouth_corners {
                            let out = Vec3::new((c.x - centre.x).signum(), 0.0, 0.0);
                            let dir = (0.6 * out + 0.8 * Vec3::Y).normalize();
                            let g = (-(p - c).length_squared() / (2.0 * sigma * sigma)).exp();
                            d += amount * self.head_size * g * dir;
                        }
                        p + d
                    })
                    .collect()
            }
            Deformation::HeadTurn { yaw_rad } => {
                let r = Quat::from_rotation_y(yaw_rad);
                positions.iter().map(|&p| self.head_centre + r * (p - self.head_centre)).collect()
            }
        }
    }
}

/// The canonical face with its mouth cut open: the triangles whose three vertices all lie on the
/// inner-lip rings are removed (from the source and the render mesh), so lips are only connected around
/// the mouth corners. Normals are recomputed.
pub fn cut_mouth(avatar: &AvatarMesh) -> Result<AvatarMesh, MeshError> {
    let on_ring = |v: u32| CANONICAL_UPPER_INNER_LIP.contains(&v) || CANONICAL_LOWER_INNER_LIP.contains(&v);
    let keep = |t: &[u32; 3]| !t.iter().all(|&v| on_ring(v));
    let source = TriMesh::new(avatar.source.positions.clone(), avatar.source.triangles.iter().copied().filter(keep).collect());
    let to_source = |r: u32| avatar.render_to_source.get(r as usize).copied().unwrap_or(u32::MAX);
    let render_triangles = avatar
        .render_triangles
        .iter()
        .copied()
        .filter(|t| keep(&[to_source(t[0]), to_source(t[1]), to_source(t[2])]))
        .collect();
    let mut cut = AvatarMesh::from_parts(
        source,
        avatar.render_positions.clone(),
        Vec::new(),
        avatar.render_uvs.clone(),
        avatar.vertex_colors.clone(),
        render_triangles,
        avatar.render_to_source.clone(),
    )?;
    cut.base_color = avatar.base_color.clone();
    Ok(cut)
}

/// Whether two source vertices share a triangle edge.
pub fn share_edge(mesh: &TriMesh, a: u32, b: u32) -> bool {
    mesh.triangles.iter().any(|t| (0..3).any(|k| {
        let (x, y) = (t[k], t[(k + 1) % 3]);
        (x == a && y == b) || (x == b && y == a)
    }))
}

/// Renders `avatar` posed at `source_positions` (per source vertex) with the rig's camera.
pub fn render_pose(avatar: &AvatarMesh, rig: &Rig, source_positions: &[Vec3]) -> Result<RenderOutput, RenderError> {
    let (mut positions, mut normals, mut scratch) = (Vec::new(), Vec::new(), Vec::new());
    if !avatar.pose_render(source_positions, &mut positions, &mut normals, &mut scratch) {
        // Wrong length: render the rest pose rather than panic; the error table will show it.
        log::warn!("oracle: {} positions for {} source vertices", source_positions.len(), avatar.source.vertex_count());
        return render(&RenderMesh::from_avatar(avatar), &rig.camera, &RenderSettings::default());
    }
    render(&RenderMesh::from_avatar(avatar).with_pose(&positions, &normals), &rig.camera, &RenderSettings::default())
}

/// The true animated frame for the deformed render `deformed` of `avatar` (module doc).
pub fn true_frame(avatar: &AvatarMesh, rig: &Rig, deformed: &RenderOutput, frame_id: u64) -> AnimatedFrame {
    let size = deformed.width;
    let n = size as usize * deformed.height as usize;
    let mut frame = AnimatedFrame::identity(frame_id, size);
    let mut displacement = vec![Vec2::ZERO; n];
    let mut known = vec![false; n];
    for i in 0..n {
        let t = deformed.triangle[i];
        if t == BACKGROUND {
            continue;
        }
        let Some(tri) = avatar.render_triangles.get(t as usize) else { continue };
        let b = deformed.bary[i];
        let corner = |k: usize| avatar.render_positions.get(tri[k] as usize).copied().unwrap_or(Vec3::ZERO);
        let rest = b[0] * corner(0) + b[1] * corner(1) + b[2] * corner(2);
        let Some(projected) = rig.camera.project(rest) else { continue };
        let pixel = Vec2::new((i % size as usize) as f32 + 0.5, (i / size as usize) as f32 + 0.5);
        displacement[i] = projected.pixel - pixel;
        known[i] = true;
        let d = rig.depth_range.normalized_from_view(deformed.depth[i]);
        frame.depth[i] = d.clamp(-1.0 + 1e-3, 1.0);
        let c = deformed.color[i];
        frame.rgb[i] = [c[0] as f32 / 127.5 - 1.0, c[1] as f32 / 127.5 - 1.0, c[2] as f32 / 127.5 - 1.0];
    }
    fill_background(&mut displacement, &mut known, size as usize);
    for (f, d) in frame.flow_source_px.iter_mut().zip(&displacement) {
        *f = (Vec2::from(*f) + *d).to_array();
    }
    frame
}

/// Breadth-first extension of the displacement into unknown pixels: each takes the mean of its already
/// filled 4-neighbours when it is reached.
fn fill_background(displacement: &mut [Vec2], known: &mut [bool], size: usize) {
    let mut queue: VecDeque<usize> = (0..known.len()).filter(|&i| known[i]).collect();
    if queue.is_empty() {
        return;
    }
    let neighbours = |i: usize| {
        let (x, y) = (i % size, i / size);
        [(x > 0).then(|| i - 1), (x + 1 < size).then(|| i + 1), (y > 0).then(|| i - size), (y + 1 < size).then(|| i + size)]
    };
    while let Some(i) = queue.pop_front() {
        for j in neighbours(i).into_iter().flatten() {
            if known[j] {
                continue;
            }
            let (mut sum, mut count) = (Vec2::ZERO, 0.0);
            for k in neighbours(j).into_iter().flatten() {
                if known[k] {
                    sum += displacement[k];
                    count += 1.0;
                }
            }
            displacement[j] = sum / count;
            known[j] = true;
            queue.push_back(j);
        }
    }
}

/// Source vertices visible in a render made with the rig's camera (module doc).
pub fn visible_vertices(rig: &Rig, positions: &[Vec3], render: &RenderOutput, tolerance: f32) -> Vec<bool> {
    positions
        .iter()
        .map(|&p| {
            let Some(q) = rig.camera.project(p) else { return false };
            let (w, h) = (render.width as i64, render.height as i64);
            if !(q.pixel.x >= 0.0 && q.pixel.y >= 0.0 && q.pixel.x < w as f32 && q.pixel.y < h as f32) {
                return false;
            }
            let (px, py) = (q.pixel.x as i64, q.pixel.y as i64);
            (-1..=1).any(|dy| {
                (-1..=1).any(|dx| {
                    let (x, y) = (px + dx, py + dy);
                    if x < 0 || y < 0 || x >= w || y >= h {
                        return false;
                    }
                    let i = (y * w + x) as usize;
                    render.triangle[i] != BACKGROUND && render.depth[i] >= q.view_depth - tolerance
                })
            })
        })
        .collect()
}

/// Per-vertex error statistics of one case.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OracleError {
    pub mean_error: f32,
    pub max_error: f32,
    /// Mean |deformed − rest| over the measured vertices.
    pub mean_magnitude: f32,
    /// `mean_error / mean_magnitude`.
    pub relative: f32,
    pub measured_vertices: usize,
}

/// Errors of `got` against `truth` over the vertices where `measured`.
pub fn measure(rest: &[Vec3], truth: &[Vec3], got: &[Vec3], measured: &[bool]) -> OracleError {
    let (mut sum_e, mut sum_m, mut max_e, mut n) = (0.0f64, 0.0f64, 0.0f32, 0usize);
    for (((r, t), g), &m) in rest.iter().zip(truth).zip(got).zip(measured) {
        if m {
            let e = (*g - *t).length();
            sum_e += f64::from(e);
            sum_m += f64::from((*t - *r).length());
            max_e = max_e.max(e);
            n += 1;
        }
    }
    let nf = n.max(1) as f64;
    let (mean_error, mean_magnitude) = ((sum_e / nf) as f32, (sum_m / nf) as f32);
    OracleError { mean_error, max_error: max_e, mean_magnitude, relative: mean_error / mean_magnitude.max(f32::MIN_POSITIVE), measured_vertices: n }
}

/// Mean downward motion (−Δy) of a vertex set.
pub fn mean_downward(rest: &[Vec3], moved: &[Vec3], vertices: &[u32]) -> f32 {
    let ds: Vec<f32> = vertices
        .iter()
        .filter_map(|&v| Some(rest.get(v as usize)?.y - moved.get(v as usize)?.y))
        .collect();
    ds.iter().sum::<f32>() / ds.len().max(1) as f32
}

/// One oracle run: the inputs, the retarget's output and the error.
#[derive(Debug, Clone)]
pub struct OracleCase {
    pub deformation: Deformation,
    pub truth: Vec<Vec3>,
    pub frame: AnimatedFrame,
    pub mesh: MeshFrame,
    pub visible: Vec<bool>,
    pub error: OracleError,
    /// The error over the visible vertices that also face the source camera (cos ≥
    /// `avatar::sampling::MIN_FACING_COSINE`, the controller sampler's rule): grazing vertices get no controllers, since
    /// their flow and depth are unreliable, so there the error measures extrapolation, much as on hidden
    /// ones. Reported beside `error`, which stays the measure the tests bound.
    pub facing_error: OracleError,
}

/// Runs one deformation through the oracle. The retargeter measures translations against the source
/// render's surface (as the daemon will) and `config` with the temporal filter off: a single frame has no history.
pub fn run_case(avatar: &AvatarMesh, rig: &Rig, layout: &FaceLayout, deformation: Deformation, config: &RetargetConfig) -> Result<OracleCase, RenderError> {
    let rest = &avatar.source.positions;
    let truth = layout.deform(rest, deformation);
    let rest_render = render_pose(avatar, rig, rest)?;
    let deformed_render = render_pose(avatar, rig, &truth)?;
    let frame = true_frame(avatar, rig, &deformed_render, 1);
    let mut config = config.clone();
    config.one_euro.enabled = false;
    let mut retargeter = Retargeter::new(rig, config);
    match SourceSurface::new(avatar, rig, &rest_render) {
        Some(surface) => retargeter.use_source_surface(rig, surface),
        None => retargeter.use_source_render(rig, &rest_render),
    }
    let mesh = retargeter.retarget(rig, &frame);
    let visible = visible_vertices(rig, rest, &rest_render, 0.5 * avatar.source.mean_edge_length());
    let error = measure(rest, &truth, &mesh.positions, &visible);
    let facing: Vec<bool> = facing_camera(avatar, rig.camera.eye()).iter().zip(&visible).map(|(&f, &seen)| f && seen).collect();
    let facing_error = measure(rest, &truth, &mesh.positions, &facing);
    Ok(OracleCase { deformation, truth, frame, mesh, visible, error, facing_error })
}

/// Why [`standard_table`] could not be made.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    #[error(transparent)]
    Bake(#[from] BakeError),
    #[error(transparent)]
    Render(#[from] RenderError),
}

/// The error table of the tests and `vfad bench retarget`: for each metric (geodesic, then Euclidean)
/// a rig baked with the defaults but `interpolation`, run through [`Deformation::STANDARD`] with the
/// default retarget config.
pub fn standard_table(avatar: &AvatarMesh, set: &ControllerSet, layout: &FaceLayout, interpolation: Interpolation) -> Result<Vec<(WeightMetric, OracleCase)>, TableError> {
    let mut table = Vec::new();
    for metric in [WeightMetric::Geodesic, WeightMetric::Euclidean] {
        let rig = bake_rig(avatar, set, &RigParams { metric, interpolation, ..RigParams::default() }, &|_, _| {})?;
        for d in Deformation::STANDARD {
            table.push((metric, run_case(avatar, &rig, layout, d, &RetargetConfig::default())?));
        }
    }
    Ok(table)
}
