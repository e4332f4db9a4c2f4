//! [`Retargeter`]: one animated frame in, the deformed avatar out (network.md §2.3 per-frame steps).
//!
//! Per frame: invert Φ at every controller (`flow.rs`) → lift old and new positions (`lift.rs`, or the
//! translation against the source surface, `source_surface.rs`) → mark
//! untracked controllers (`tracking.rs`) → One-Euro filter the tracked translations (`filter.rs`) →
//! optionally fit and remove the global rigid motion (`rigid.rs`) → blend the (residual) translations per
//! vertex and smooth (`blend.rs`) → re-apply the rigid motion. All buffers live in the struct: no
//! allocation per frame in steady state with [`Retargeter::retarget_into`].

use glam::{Quat, Vec2, Vec3, Vec3A, Vec4};
use vfa_geometry::render::RenderOutput;
use vfa_geometry::Aabb;

use super::blend::{blend, blend_pose, pack_controllers, pose, smooth, WeightTable};
use super::impute::ControllerNeighbours;
use super::config::RetargetConfig;
use super::filter::OneEuroBank;
use super::flow::FlowField;
use super::lift::{animated_view_depth, render_view_depth, Lifter};
use super::rigid::{fit_rigid, fit_rigid_robust, RigidMotion};
use super::source_surface::SourceSurface;
use super::tracking::{mark_jumps, ControllerStatus};
use crate::avatar::Rig;
use crate::frames::{AnimatedFrame, MeshFrame, MeshQuality};

/// With a [`SourceSurface`], a pixel's translation farther than this many pixel footprints (at the
/// middle of the rig's depth range) from its 3×3 block's median is taken for another surface's. Measured
/// on the oracle's Suzanne smile (468 controllers, inverse-square, a 4×4 block then): no rejection
/// 16.1 %, 1 pixel 12.3 %, 0.3 pixel 11.7 % but jaw open 1.7 → 1.8 %; 1 keeps the face's own stretch.
pub const SURFACE_OUTLIER_PIXELS: f32 = 1.0;

/// The retarget state of one rig.
pub struct Retargeter {
    config: RetargetConfig,
    rig_key: String,
    vertex_count: usize,
    /// Controller weights with `u16` indices (the per-frame blend streams this table; see `blend.rs`).
    weights: WeightTable<u16>,
    smoothing: WeightTable<u32>,
    /// For signed (MLS) weight tables: whom an untracked controller borrows its motion from (`impute.rs`).
    neighbours: Option<ControllerNeighbours>,
    /// Scratch: translations and tracked flags with the imputed controllers filled in.
    imputed_local: Vec<Vec3A>,
    imputed_active: Vec<f32>,
    /// Rest positions as `Vec3A`, the blend's layout.
    rest: Vec<Vec3A>,
    /// Scratch: the controllers packed for the blend (`blend::pack_controllers`).
    packed: Vec<Vec4>,
    passes: u32,
    lambda: f32,
    /// Per controller: the "old" end of its translation (see `lift.rs`), rest positions, source pixels.
    old_positions: Vec<Vec3A>,
    /// The source render as geometry ([`Retargeter::use_source_surface`]), and how far a pixel's
    /// translation may lie from its block's median before it counts as another surface's.
    surface: Option<(SourceSurface, f32)>,
    rest_controllers: Vec<Vec3>,
    source_pixels: Vec<Vec2>,
    /// Rest bounding-box centre (the head centre of `MeshFrame::head_rotation`) and diagonal.
    head_centre: Vec3,
    head_size: f32,
    lifter: Option<(u32, Lifter)>,
    triangles: Vec<[u32; 3]>,
    // Per-frame scratch.
    status: Vec<ControllerStatus>,
    moved: Vec<Vec3A>,
    translation: Vec<Vec3A>,
    local: Vec<Vec3A>,
    active: Vec<f32>,
    delta: Vec<Vec3A>,
    scratch: Vec<Vec3A>,
    /// Scratch of the robust rigid fit.
    residuals: Vec<f32>,
    filter: OneEuroBank,
    /// What the last good frame was posed from (controller residuals, tracked flags, rigid motion): a
    /// face-lost frame re-poses it instead of every frame copying the whole mesh aside.
    last_good: Option<GoodPose>,
    last_rigid: RigidMotion,
}

impl Retargeter {
    /// Prepares the rig's tables. `config` should have passed [`RetargetConfig::validate`]. The "old"
    /// controller positions are the rest positions until [`Retargeter::use_source_render`].
    pub fn new(rig: &Rig, config: RetargetConfig) -> Retargeter {
        let n = rig.vertex_count.min(rig.rest_positions.len());
        let c = rig.controllers.len();
        if c > u16::MAX as usize + 1 {
            log::warn!("rig {}: {c} controllers; only the first 65536 can be addressed, slots of the others are dropped", rig.key);
        }
        let weights = WeightTable::<u16>::new(&rig.weights, n, c, |_| 0);
        let smoothing = WeightTable::new(&rig.smoothing, n, n, |v| v as u32);
        if weights.dropped_slots + smoothing.dropped_slots > 0 {
            log::warn!(
                "rig {}: {} controller-weight and {} smoothing slots index out of range and are ignored",
                rig.key,
                weights.dropped_slots,
                smoothing.dropped_slots
            );
        }
        let neighbours = weights.signed.then(|| ControllerNeighbours::new(rig));
        let bbox = Aabb::from_points(&rig.rest_positions[..n]);
        let passes = config.smoothing_passes.unwrap_or(rig.params.smoothing_passes);
        let lambda = config.smoothing_lambda.unwrap_or(rig.params.smoothing_lambda).clamp(0.0, 1.0);
        Retargeter {
            rig_key: rig.key.clone(),
            vertex_count: n,
            weights,
            smoothing,
            neighbours,
            imputed_local: Vec::new(),
            imputed_active: Vec::new(),
            rest: rig.rest_positions[..n].iter().map(|&p| Vec3A::from(p)).collect(),
            packed: Vec::new(),
            passes,
            lambda,
            old_positions: rig.controllers.iter().map(|c| c.rest_position.into()).collect(),
            surface: None,
            rest_controllers: rig.controllers.iter().map(|c| c.rest_position).collect(),
            source_pixels: rig.controllers.iter().map(|c| Vec2::from(c.source_pixel)).collect(),
            head_centre: if bbox.is_empty() { Vec3::ZERO } else { bbox.center() },
            head_size: bbox.diagonal(),
            lifter: None,
            triangles: Vec::new(),
            status: vec![ControllerStatus::Tracked; c],
            moved: vec![Vec3A::ZERO; c],
            translation: vec![Vec3A::ZERO; c],
            local: vec![Vec3A::ZERO; c],
            active: vec![1.0; c],
            delta: vec![Vec3A::ZERO; n],
            scratch: vec![Vec3A::ZERO; n],
            residuals: Vec::new(),
            filter: OneEuroBank::new(c),
            last_good: None,
            last_rigid: RigidMotion::IDENTITY,
            config,
        }
    }

    /// Takes the "old" controller positions from the source render's depth, sampled like the animated
    /// depth (`lift.rs` explains why); controllers on background pixels keep their rest position.
    pub fn use_source_render(&mut self, rig: &Rig, source: &RenderOutput) {
        if source.width != rig.camera.width || source.height != rig.camera.height || source.width != source.height {
            log::warn!(
                "source render is {}×{}, rig camera {}×{}: keeping rest positions as the old controller positions",
                source.width,
                source.height,
                rig.camera.width,
                rig.camera.height
            );
            return;
        }
        let lifter = Lifter::new(&rig.camera, rig.camera.width);
        for (old, (&px, &rest)) in self.old_positions.iter_mut().zip(self.source_pixels.iter().zip(&self.rest_controllers)) {
            *old = match render_view_depth(&source.depth, source.width, px) {
                Some(d) => lifter.unproject(px, d).into(),
                None => rest.into(),
            };
        }
    }

    /// Measures each controller's translation against the source render's exact surface
    /// (`source_surface.rs` explains why) instead of sampled depth and "old" positions: `surface` must be
    /// built from the render of this rig's avatar with its camera ([`SourceSurface::new`] checks the
    /// size). A controller whose pixels have no source point is untracked, as on background.
    pub fn use_source_surface(&mut self, rig: &Rig, surface: SourceSurface) {
        let lifter = Lifter::new(&rig.camera, rig.camera.width);
        let (centre, mid) = (Vec2::new(0.5 * rig.camera.width as f32, 0.5 * rig.camera.height as f32), 0.5 * (rig.depth_range.near + rig.depth_range.far));
        let pixel = lifter.unproject(centre + Vec2::X, mid).distance(lifter.unproject(centre, mid));
        self.surface = Some((surface, SURFACE_OUTLIER_PIXELS * pixel));
    }

    /// Source-mesh triangles, so output frames carry area-weighted normals (without them `normals` is
    /// left empty: the rig stores no topology).
    pub fn set_triangles(&mut self, triangles: &[[u32; 3]]) {
        self.triangles.clear();
        self.triangles.extend(triangles.iter().filter(|t| t.iter().all(|&i| (i as usize) < self.vertex_count)));
    }

    pub fn config(&self) -> &RetargetConfig {
        &self.config
    }

    /// This frame's status of every controller (rig order).
    pub fn controller_status(&self) -> &[ControllerStatus] {
        &self.status
    }

    /// This frame's (filtered) world-frame translation of every controller; meaningless for untracked ones.
    pub fn controller_translations(&self) -> &[Vec3A] {
        &self.translation
    }

    /// The rigid motion fitted this frame (identity with rigid tracking off).
    pub fn rigid_motion(&self) -> RigidMotion {
        self.last_rigid
    }

    /// Forgets temporal state (filter history, last good pose).
    pub fn reset(&mut self) {
        self.filter.reset();
        self.last_good = None;
    }

    /// [`Retargeter::retarget_into`] into a new frame.
    pub fn retarget(&mut self, rig: &Rig, frame: &AnimatedFrame) -> MeshFrame {
        let mut out = MeshFrame {
            frame_id: 0,
            positions: Vec::new(),
            normals: Vec::new(),
            head_rotation: Quat::IDENTITY,
            head_translation: Vec3::ZERO,
            capture_timestamp_ns: 0,
            publish_timestamp_ns: 0,
            quality: MeshQuality::default(),
        };
        self.retarget_into(rig, frame, &mut out);
        out
    }

    /// Retargets one frame into `out`, reusing its buffers. A frame that does not fit the rig (wrong
    /// buffer lengths) or where too few controllers are tracked gives `face_lost` and the last good pose.
    /// `publish_timestamp_ns` is left for the publisher.
    pub fn retarget_into(&mut self, rig: &Rig, frame: &AnimatedFrame, out: &mut MeshFrame) {
        if rig.key != self.rig_key || rig.vertex_count.min(rig.rest_positions.len()) != self.vertex_count {
            log::warn!("retargeter was built for rig {} but got rig {}; rebuilding", self.rig_key, rig.key);
            let triangles = std::mem::take(&mut self.triangles);
            *self = Retargeter::new(rig, self.config.clone());
            self.triangles = triangles;
        }
        out.frame_id = frame.frame_id;
        out.capture_timestamp_ns = frame.capture_timestamp_ns;
        let total = self.status.len();
        out.quality = MeshQuality { face_lost: false, untracked_controllers: 0, total_controllers: total as u32 };
        let tracked = self.track(rig, frame);
        let untracked = total - tracked;
        out.quality.untracked_controllers = untracked as u32;
        let enough = tracked > 0 && tracked as f32 >= self.config.min_tracked_fraction * total as f32;
        let rigid = if self.config.rigid && enough { self.fit_and_localise() } else { Some(RigidMotion::IDENTITY) };
        let Some(rigid) = rigid.filter(|_| enough) else {
            self.hold(rig, out);
            return;
        };
        if !self.config.rigid {
            self.local.copy_from_slice(&self.translation);
        }
        self.last_rigid = rigid;
        self.pose_into(rigid, &mut out.positions);
        self.finish(rigid, out);
        let good = self.last_good.get_or_insert_with(GoodPose::default);
        good.local.clear();
        good.local.extend_from_slice(&self.local);
        good.active.clear();
        good.active.extend_from_slice(&self.active);
        good.rigid = rigid;
    }

    /// Blend `self.local` over the tracked controllers (`self.active`), smooth with passes > 0, and pose.
    fn pose_into(&mut self, rigid: RigidMotion, positions: &mut Vec<Vec3>) {
        match &self.neighbours {
            Some(neighbours) if self.active.iter().any(|&a| a == 0.0) => {
                self.imputed_local.clone_from(&self.local);
                self.imputed_active.clone_from(&self.active);
                neighbours.impute(&mut self.imputed_local, &mut self.imputed_active);
                pack_controllers(&self.imputed_local, &self.imputed_active, &mut self.packed);
            }
            _ => pack_controllers(&self.local, &self.active, &mut self.packed),
        }
        if self.passes == 0 {
            blend_pose(&self.weights, &self.packed, &self.rest, &rigid, positions);
        } else {
            blend(&self.weights, &self.packed, &mut self.delta);
            smooth(&self.smoothing, &mut self.delta, &mut self.scratch, self.passes, self.lambda);
            pose(&self.rest, &self.delta, &rigid, positions);
        }
    }

    /// Steps 1–4: inversion, lifting, untracked marks, jumps, filter. Returns the tracked count.
    fn track(&mut self, rig: &Rig, frame: &AnimatedFrame) -> usize {
        let size = frame.size;
        let n = size as usize * size as usize;
        let flow = match FlowField::new(size, &frame.flow_source_px) {
            Some(f) if frame.depth.len() == n => f,
            _ => {
                log::warn!(
                    "animated frame {}: size {} but {} flow and {} depth samples; treated as face lost",
                    frame.frame_id,
                    size,
                    frame.flow_source_px.len(),
                    frame.depth.len()
                );
                self.status.iter_mut().for_each(|s| *s = ControllerStatus::LeftImage);
                return 0;
            }
        };
        let lifter = match self.lifter {
            Some((s, l)) if s == size => l,
            _ => {
                let l = Lifter::new(&rig.camera, size);
                self.lifter = Some((size, l));
                l
            }
        };
        let scale = lifter.image_from_frame;
        for c in 0..self.status.len() {
            let s_frame = self.source_pixels[c] / scale;
            let inv = flow.invert(s_frame, s_frame, &self.config.flow);
            self.status[c] = if !inv.converged {
                ControllerStatus::NotConverged
            } else if !flow.contains(inv.pixel) {
                ControllerStatus::LeftImage
            } else {
                let translation = match &self.surface {
                    Some((surface, tolerance)) => surface.translation_at(frame, &lifter, &rig.depth_range, inv.pixel, *tolerance).map(Vec3A::from),
                    None => animated_view_depth(&frame.depth, size, inv.pixel, &rig.depth_range)
                        .map(|d| Vec3A::from(lifter.unproject(inv.pixel * scale, d)) - self.old_positions[c]),
                };
                match translation {
                    Some(t) => {
                        self.translation[c] = t;
                        self.moved[c] = Vec3A::from(self.rest_controllers[c]) + self.translation[c];
                        ControllerStatus::Tracked
                    }
                    None => ControllerStatus::OnBackground,
                }
            }
        }
        self.mark_jumps();
        for (a, s) in self.active.iter_mut().zip(&self.status) {
            *a = if s.is_tracked() { 1.0 } else { 0.0 };
        }
        if self.config.one_euro.enabled {
            let dt = self.filter.step_seconds(frame.capture_timestamp_ns, &self.config.one_euro);
            let status = &self.status;
            self.filter.filter(&mut self.translation, dt, &self.config.one_euro, |i| status[i].is_tracked());
        }
        self.status.iter().filter(|s| s.is_tracked()).count()
    }

    /// Jump test on the non-rigid part of the motion when rigid tracking is on (a head turn moves far
    /// controllers far, which is no jump), on the raw translations otherwise. Expects `moved` = rest + t.
    fn mark_jumps(&mut self) {
        let config = self.config.jump;
        if self.config.rigid {
            let status = &self.status;
            if let Some(fit) = fit_rigid(&self.rest_controllers, &self.moved, |i| status[i].is_tracked()) {
                for (l, (&rest, &m)) in self.local.iter_mut().zip(self.rest_controllers.iter().zip(&self.moved)) {
                    *l = m - Vec3A::from(fit.apply(rest));
                }
                mark_jumps(&self.local, &mut self.status, self.head_size, &config);
                return;
            }
        }
        mark_jumps(&self.translation, &mut self.status, self.head_size, &config);
    }

    /// Fits the rigid motion on the tracked, filtered controllers and writes the local residuals in the
    /// rest frame: local = R⁻¹(rest + t − T) − rest.
    fn fit_and_localise(&mut self) -> Option<RigidMotion> {
        for (m, (&rest, &t)) in self.moved.iter_mut().zip(self.rest_controllers.iter().zip(&self.translation)) {
            *m = Vec3A::from(rest) + t;
        }
        let status = &self.status;
        let f = self.config.rigid_inlier_factor;
        let fit = if f > 0.0 {
            // Floor 0.1 % of the head: an (almost) exact rigid motion keeps every controller as an inlier.
            fit_rigid_robust(&self.rest_controllers, &self.moved, |i| status[i].is_tracked(), f, 1e-3 * self.head_size, &mut self.residuals)?
        } else {
            fit_rigid(&self.rest_controllers, &self.moved, |i| status[i].is_tracked())?
        };
        let inverse = fit.inverse();
        for (l, (&rest, &m)) in self.local.iter_mut().zip(self.rest_controllers.iter().zip(&self.moved)) {
            *l = Vec3A::from(inverse.apply(Vec3::from(m)) - rest);
        }
        Some(fit)
    }

    fn hold(&mut self, rig: &Rig, out: &mut MeshFrame) {
        out.quality.face_lost = true;
        self.filter.reset();
        out.positions.clear();
        let motion = match self.last_good.take() {
            Some(good) => {
                // This frame's tracking is discarded: re-pose the last good frame from its inputs.
                self.local.copy_from_slice(&good.local);
                self.active.copy_from_slice(&good.active);
                self.pose_into(good.rigid, &mut out.positions);
                let motion = good.rigid;
                self.last_good = Some(good);
                motion
            }
            None => {
                out.positions.extend_from_slice(&rig.rest_positions[..self.vertex_count]);
                RigidMotion::IDENTITY
            }
        };
        self.finish(motion, out);
    }

    fn finish(&self, rigid: RigidMotion, out: &mut MeshFrame) {
        // x' = R x + T = R (x − c) + c + (T + R c − c): rotation about the head centre, then translation.
        out.head_rotation = rigid.rotation;
        out.head_translation = rigid.translation + rigid.rotation * self.head_centre - self.head_centre;
        if self.triangles.is_empty() {
            out.normals.clear();
        } else {
            area_normals_into(&out.positions, &self.triangles, &mut out.normals);
        }
    }
}

/// The inputs of the last good pose (see `Retargeter::last_good`).
#[derive(Debug, Clone, Default)]
struct GoodPose {
    local: Vec<Vec3A>,
    active: Vec<f32>,
    rigid: RigidMotion,
}

/// Area-weighted vertex normals (the same rule as `TriMesh::vertex_normals_into`, on indices checked by
/// `set_triangles`).
fn area_normals_into(positions: &[Vec3], triangles: &[[u32; 3]], out: &mut Vec<Vec3>) {
    out.clear();
    out.resize(positions.len(), Vec3::ZERO);
    for t in triangles {
        let (Some(&a), Some(&b), Some(&c)) = (positions.get(t[0] as usize), positions.get(t[1] as usize), positions.get(t[2] as usize)) else {
            continue;
        };
        let n = (b - a).cross(c - a);
        for &i in t {
            if let Some(o) = out.get_mut(i as usize) {
                *o += n;
            }
        }
    }
    out.iter_mut().for_each(|n| *n = n.normalize_or_zero());
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::avatar::{bake_rig, ControllerBinding, ControllerSet, RigParams, WeightMetric};
    use crate::retarget::oracle::render_pose;
    use vfa_geometry::weld::WeldOptions;
    use vfa_geometry::AvatarMesh;

    /// A curved 31×31 sheet facing +Z with every 5th vertex (in both directions) a controller.
    fn sheet_rig() -> (AvatarMesh, Rig) {
        let side = 31u32;
        let positions: Vec<Vec3> = (0..side * side)
            .map(|i| {
                let (x, y) = ((i % side) as f32 / 15.0 - 1.0, (i / side) as f32 / 15.0 - 1.0);
                Vec3::new(x, y, 0.4 * (1.0 - x * x) * (1.0 - 0.5 * y * y))
            })
            .collect();
        let mut triangles = Vec::new();
        for y in 0..side - 1 {
            for x in 0..side - 1 {
                let i = y * side + x;
                triangles.push([i, i + 1, i + side + 1]);
                triangles.push([i, i + side + 1, i + side]);
            }
        }
        let avatar = AvatarMesh::from_render_data(positions, vec![], vec![], vec![], triangles, &WeldOptions::default()).unwrap();
        let bindings = (0..side * side)
            .filter(|i| (i % side) % 5 == 0 && (i / side) % 5 == 0)
            .map(|v| ControllerBinding { landmark: v, vertex: v })
            .collect();
        let set = ControllerSet::new(avatar.source.vertex_count(), "test sheet", bindings);
        let params = RigParams { metric: WeightMetric::Euclidean, render_size: 128, ..RigParams::default() };
        let rig = bake_rig(&avatar, &set, &params, &|_, _| {}).unwrap();
        (avatar, rig)
    }

    fn rest_frame(rig: &Rig, render: &RenderOutput) -> AnimatedFrame {
        let mut frame = AnimatedFrame::identity(1, render.width);
        for (d, (&v, &t)) in frame.depth.iter_mut().zip(render.depth.iter().zip(&render.triangle)) {
            if t != vfa_geometry::render::BACKGROUND {
                *d = rig.depth_range.normalized_from_view(v);
            }
        }
        frame
    }

    #[test]
    fn identity_flow_and_rest_depth_give_rest_pose() {
        let (avatar, rig) = sheet_rig();
        let render = render_pose(&avatar, &rig, &avatar.source.positions).unwrap();
        let size = avatar.bounding_box().diagonal();
        for rigid in [false, true] {
            let mut r = Retargeter::new(&rig, RetargetConfig { rigid, ..RetargetConfig::default() });
            r.use_source_render(&rig, &render);
            r.set_triangles(&avatar.source.triangles);
            let out = r.retarget(&rig, &rest_frame(&rig, &render));
            assert!(!out.quality.face_lost);
            assert_eq!(out.quality.untracked_controllers, 0, "{:?}", r.controller_status());
            let worst = out.positions.iter().zip(&rig.rest_positions).map(|(a, b)| a.distance(*b)).fold(0.0, f32::max);
            assert!(worst < 1e-5 * size, "rigid {rigid}: worst {worst} (size {size})");
            assert_eq!(out.normals.len(), out.positions.len());
            assert!(out.head_rotation.angle_between(Quat::IDENTITY) < 1e-4);
        }
    }

    #[test]
    fn image_translation_moves_controllers_by_unprojected_amount() {
        let (avatar, rig) = sheet_rig();
        let render = render_pose(&avatar, &rig, &avatar.source.positions).unwrap();
        let rest = rest_frame(&rig, &render);
        // The animated image is the source shifted by (dx, dy) = (3, −2) whole pixels.
        let (dx, dy) = (3i64, -2i64);
        let size = rest.size as i64;
        let mut frame = AnimatedFrame::identity(1, rest.size);
        for y in 0..size {
            for x in 0..size {
                let i = (y * size + x) as usize;
                frame.flow_source_px[i] = [x as f32 + 0.5 - dx as f32, y as f32 + 0.5 - dy as f32];
                let (sx, sy) = (x - dx, y - dy);
                if sx >= 0 && sy >= 0 && sx < size && sy < size {
                    frame.depth[i] = rest.depth[(sy * size + sx) as usize];
                }
            }
        }
        let config = RetargetConfig {
            rigid: false,
            one_euro: crate::retarget::OneEuroConfig { enabled: false, ..Default::default() },
            ..RetargetConfig::default()
        };
        let mut r = Retargeter::new(&rig, config);
        r.use_source_render(&rig, &render);
        let out = r.retarget(&rig, &frame);
        assert!(!out.quality.face_lost);
        let lifter = Lifter::new(&rig.camera, rest.size);
        let mut checked = 0;
        for (c, ctl) in rig.controllers.iter().enumerate() {
            if !r.controller_status()[c].is_tracked() {
                continue;
            }
            let s = Vec2::from(ctl.source_pixel);
            let d = render_view_depth(&render.depth, render.width, s).unwrap();
            let expected = lifter.unproject(s + Vec2::new(dx as f32, dy as f32), d) - lifter.unproject(s, d);
            let got = Vec3::from(r.controller_translations()[c]);
            assert!((got - expected).length() < 1e-4 * (1.0 + expected.length()), "controller {c}: {got} vs {expected}");
            checked += 1;
        }
        assert!(checked * 10 >= rig.controllers.len() * 9, "only {checked} of {} tracked", rig.controllers.len());
        // Vertices far from the border move like their controllers: a lateral shift, no depth change.
        let mid = rig.controllers.len() / 2;
        let t = Vec3::from(r.controller_translations()[mid]);
        assert!(t.x > 0.0 && t.y > 0.0, "{t}");
    }

    #[test]
    fn malformed_frame_is_face_lost_with_rest_pose() {
        let (_, rig) = sheet_rig();
        let mut r = Retargeter::new(&rig, RetargetConfig::default());
        let mut frame = AnimatedFrame::identity(3, 128);
        frame.depth.truncate(10);
        let out = r.retarget(&rig, &frame);
        assert!(out.quality.face_lost);
        assert_eq!(out.quality.untracked_controllers, out.quality.total_controllers);
        assert_eq!(out.positions, rig.rest_positions);
        // All background: every controller lands on background.
        let out = r.retarget(&rig, &AnimatedFrame::identity(4, 128));
        assert!(out.quality.face_lost);
        assert!(r.controller_status().iter().all(|s| *s == ControllerStatus::OnBackground));
    }
}
