//! One camera's pinhole render split into two layers: the static room, rendered once per simulator, and
//! the actor, rendered per frame only inside the pinhole window its vertices project into. Where both
//! cover a pixel the nearer wins, ties to the actor — what one render of actor-then-room triangles gives
//! (the rasteriser keeps the first of equal depths), at a fraction of the pixels.

use vfa_geometry::camera::Camera;
use vfa_geometry::render::{render_into, RenderMesh, RenderOutput, RenderSettings, BACKGROUND};

use super::scene::{Room, Scene};
use super::view::LensView;
use super::SensorError;

/// Extra pixels around the projected vertices' extent (the rasteriser samples pixel centres inside the
/// triangles, so one is enough; two absorb the crop camera's float rounding).
const WINDOW_MARGIN_PX: f32 = 2.0;

/// A rectangle of the pinhole image, pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Window {
    pub x0: u32,
    pub y0: u32,
    pub width: u32,
    pub height: u32,
}

impl Window {
    /// The window's pixels as full-image row ranges: (full index of the row start, window index of it).
    pub fn rows(&self, image_width: u32) -> impl Iterator<Item = (usize, usize)> + '_ {
        let (x0, y0, w) = (self.x0 as usize, self.y0 as usize, self.width as usize);
        let iw = image_width as usize;
        (0..self.height as usize).map(move |r| ((y0 + r) * iw + x0, r * w))
    }
}

/// What the camera sees at one pinhole pixel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Hit {
    /// Actor triangle (index into the scene's head triangles) and barycentrics.
    Actor(u32, [f32; 3]),
    /// Room triangle (index into the room's own triangle list) and barycentrics.
    Room(u32, [f32; 3]),
    Nothing,
}

#[derive(Debug, Clone)]
pub struct Layers {
    /// Full pinhole render of the room alone (triangle ids are the room's own).
    pub room: RenderOutput,
    /// The actor's render inside `window` (window-sized; triangle ids are the scene's head triangles).
    pub actor: RenderOutput,
    pub window: Option<Window>,
    image_width: u32,
    image_height: u32,
}

impl Layers {
    pub fn new(
        room: &Room,
        pinhole: &Camera,
        settings: &RenderSettings,
    ) -> Result<Layers, SensorError> {
        let mesh = RenderMesh {
            positions: &room.positions,
            normals: &[],
            uvs: &[],
            colors: &[],
            triangles: &room.triangles,
            texture: None,
        };
        let mut room_render = RenderOutput::default();
        render_into(&mesh, pinhole, settings, &mut room_render)?;
        Ok(Layers {
            room: room_render,
            actor: RenderOutput::default(),
            window: None,
            image_width: pinhole.width,
            image_height: pinhole.height,
        })
    }

    /// Renders the scene's actor into the window its vertices span (the whole image if any vertex is
    /// behind the camera's near plane, where projection bounds mean nothing).
    pub fn render_actor(
        &mut self,
        scene: &Scene,
        view: &LensView,
        settings: &RenderSettings,
    ) -> Result<(), SensorError> {
        let pinhole = &view.pinhole;
        let positions = scene.positions.get(..scene.head_vertices).unwrap_or(&[]);
        let triangles = scene.triangles.get(..scene.head_triangles).unwrap_or(&[]);
        self.window = self.actor_window(positions, triangles, pinhole);
        let Some(window) = self.window else {
            return Ok(());
        };
        let crop = crop_camera(view, window)?;
        let mesh = RenderMesh {
            positions,
            normals: &[],
            uvs: &[],
            colors: &[],
            triangles,
            texture: None,
        };
        render_into(&mesh, &crop, settings, &mut self.actor)?;
        Ok(())
    }

    fn actor_window(
        &self,
        positions: &[glam::Vec3],
        triangles: &[[u32; 3]],
        pinhole: &Camera,
    ) -> Option<Window> {
        if triangles.is_empty() {
            return None;
        }
        let full = Window {
            x0: 0,
            y0: 0,
            width: self.image_width,
            height: self.image_height,
        };
        let (mut min, mut max) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
        // Only vertices some triangle uses: bounds of the drawn geometry.
        for &k in triangles.iter().flatten() {
            let p = positions.get(k as usize)?;
            let projected = match pinhole.project(*p) {
                Some(q) if q.view_depth >= pinhole.near && q.pixel.is_finite() => q,
                _ => return Some(full),
            };
            for a in 0..2 {
                min[a] = min[a].min(projected.pixel[a]);
                max[a] = max[a].max(projected.pixel[a]);
            }
        }
        let clamp = |v: f32, limit: u32| (v.max(0.0) as u32).min(limit);
        let x0 = clamp((min[0] - WINDOW_MARGIN_PX).floor(), self.image_width);
        let y0 = clamp((min[1] - WINDOW_MARGIN_PX).floor(), self.image_height);
        let x1 = clamp((max[0] + WINDOW_MARGIN_PX).ceil(), self.image_width);
        let y1 = clamp((max[1] + WINDOW_MARGIN_PX).ceil(), self.image_height);
        (x1 > x0 && y1 > y0).then_some(Window {
            x0,
            y0,
            width: x1 - x0,
            height: y1 - y0,
        })
    }

    /// The actor's window index of full pinhole index `k`, if inside the window.
    #[inline]
    fn window_index(&self, k: usize) -> Option<usize> {
        let w = self.window?;
        let iw = self.image_width as usize;
        let (x, y) = (k % iw, k / iw);
        let (wx, wy) = (x.checked_sub(w.x0 as usize)?, y.checked_sub(w.y0 as usize)?);
        (wx < w.width as usize && wy < w.height as usize).then_some(wy * w.width as usize + wx)
    }

    /// Whether the actor's pixel `j` (window index) is in front of the room's pixel `k` (full index).
    #[inline]
    pub fn actor_wins(&self, j: usize, k: usize) -> bool {
        let t = self.actor.triangle.get(j).copied().unwrap_or(BACKGROUND);
        if t == BACKGROUND {
            return false;
        }
        let room_depth = self.room.depth.get(k).copied().unwrap_or(0.0);
        let actor_depth = self.actor.depth.get(j).copied().unwrap_or(f32::INFINITY);
        room_depth <= 0.0 || actor_depth <= room_depth
    }

    /// What full pinhole pixel `k` shows.
    #[inline]
    pub fn hit(&self, k: usize) -> Hit {
        if let Some(j) = self.window_index(k) {
            if self.actor_wins(j, k) {
                let t = self.actor.triangle.get(j).copied().unwrap_or(BACKGROUND);
                return Hit::Actor(t, self.actor.bary.get(j).copied().unwrap_or([0.0; 3]));
            }
        }
        match self.room.triangle.get(k).copied() {
            Some(t) if t != BACKGROUND => {
                Hit::Room(t, self.room.bary.get(k).copied().unwrap_or([0.0; 3]))
            }
            _ => Hit::Nothing,
        }
    }

    /// View depth of the nearer layer at full pinhole pixel `k`; 0 where nothing was rendered.
    pub fn depth_at(&self, k: usize) -> f32 {
        if let Some(j) = self.window_index(k) {
            if self.actor_wins(j, k) {
                return self.actor.depth.get(j).copied().unwrap_or(0.0);
            }
        }
        self.room.depth.get(k).copied().unwrap_or(0.0)
    }
}

/// The pinhole camera restricted to `window`: same pose and focal lengths, principal point shifted.
fn crop_camera(view: &LensView, window: Window) -> Result<Camera, SensorError> {
    let pinhole = &view.pinhole;
    // As in `LensView::new`: the renderer's principal point is the index one + 0.5.
    Camera::from_intrinsics(
        view.fx,
        view.fy,
        view.cx + 0.5 - window.x0 as f32,
        view.cy + 0.5 - window.y0 as f32,
        window.width,
        window.height,
        pinhole.near,
        pinhole.far,
        pinhole.camera_from_world,
    )
    .map_err(|e| SensorError::Calibration(format!("actor window camera: {e}")))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may abort on unexpected failures
mod tests {
    use glam::{Mat4, Vec2, Vec3};
    use vfa_geometry::render::render;

    use super::super::calibration::synthetic_calibration;
    use super::*;

    #[test]
    fn layers_match_one_render_of_actor_and_room() {
        let room = Room::new(3);
        let cal = synthetic_calibration();
        let view = LensView::new(&cal.color.intrinsics, Mat4::IDENTITY, "colour").unwrap();
        // A tilted quad 0.8 m ahead (partly in front of the poster) and one triangle reaching behind the
        // camera (forces the whole-image window).
        let actor_positions = [
            Vec3::new(-0.2, -0.15, 0.75),
            Vec3::new(0.25, -0.2, 0.85),
            Vec3::new(0.2, 0.2, 0.8),
            Vec3::new(-0.2, 0.15, 0.7),
        ];
        for (positions, triangles) in [
            (actor_positions.to_vec(), vec![[0u32, 1, 2], [0, 2, 3]]),
            (
                vec![
                    Vec3::new(-0.1, 0.1, 0.5),
                    Vec3::new(0.1, 0.1, 0.5),
                    Vec3::new(0.0, 0.3, -0.5),
                ],
                vec![[0, 1, 2]],
            ),
        ] {
            let n = positions.len();
            let mut scene = Scene {
                positions: positions.clone(),
                normals: vec![Vec3::Z; n],
                uvs: vec![Vec2::ZERO; n],
                triangles: triangles.clone(),
                head_vertices: n,
                head_triangles: triangles.len(),
            };
            scene.positions.extend_from_slice(&room.positions);
            scene
                .triangles
                .extend(room.triangles.iter().map(|t| t.map(|k| k + n as u32)));
            let settings = RenderSettings::default();
            let mut layers = Layers::new(&room, &view.pinhole, &settings).unwrap();
            layers.render_actor(&scene, &view, &settings).unwrap();
            let mesh = RenderMesh {
                positions: &scene.positions,
                normals: &[],
                uvs: &[],
                colors: &[],
                triangles: &scene.triangles,
                texture: None,
            };
            let whole = render(&mesh, &view.pinhole, &settings).unwrap();
            let (mut actor, mut mismatched) = (0, 0);
            for k in 0..whole.triangle.len() {
                let expected = match whole.triangle[k] {
                    BACKGROUND => None,
                    t if (t as usize) < triangles.len() => Some(t),
                    t => Some(t - triangles.len() as u32 + 1_000_000),
                };
                let got = match layers.hit(k) {
                    Hit::Actor(t, _) => Some(t),
                    Hit::Room(t, _) => Some(t + 1_000_000),
                    Hit::Nothing => None,
                };
                actor += usize::from(matches!(layers.hit(k), Hit::Actor(..)));
                if got != expected || (layers.depth_at(k) - whole.depth[k]).abs() > 1e-4 {
                    mismatched += 1;
                }
            }
            assert!(actor > 1000, "{actor}");
            // The window camera's float rounding may move a sample exactly on an edge; nothing more.
            assert!(
                mismatched <= 10,
                "{mismatched} of {actor} actor pixels differ"
            );
        }
        let whole_window = Window {
            x0: 0,
            y0: 0,
            width: view.pinhole.width,
            height: view.pinhole.height,
        };
        let mut layers = Layers::new(&room, &view.pinhole, &RenderSettings::default()).unwrap();
        let behind = Scene {
            positions: vec![
                Vec3::new(0.0, 0.0, 0.5),
                Vec3::new(0.1, 0.0, 0.5),
                Vec3::new(0.0, 0.1, -0.5),
            ],
            triangles: vec![[0, 1, 2]],
            head_vertices: 3,
            head_triangles: 1,
            ..Scene::default()
        };
        layers
            .render_actor(&behind, &view, &RenderSettings::default())
            .unwrap();
        assert_eq!(layers.window, Some(whole_window));
        layers
            .render_actor(&Scene::default(), &view, &RenderSettings::default())
            .unwrap();
        assert_eq!(layers.window, None, "no actor triangles, no window");
    }
}
