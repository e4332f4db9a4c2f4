//! The Azure Kinect simulation: renders an [`ActorFrame`] in a room as the device delivers captures —
//! MJPEG colour 1280×720 through the colour lens, NFOV depth 640×576 in millimetres from the depth camera
//! (pose from the calibration's extrinsics) with the device's noise and holes, active IR, and 30 fps
//! device timestamps (colour and depth share one device time, like a synchronised capture).
//!
//! Both cameras are rendered with vfa-geometry's rasteriser as pinhole images slightly wider than their
//! lenses; every output pixel is then looked up along its exact Brown–Conrady ray (vfa-backend's
//! unprojection, precomputed once), so the synthetic images obey the project's own camera model.

pub mod calibration;
mod color;
mod depth;
mod host_clock;
mod layers;
pub mod rng;
pub mod scene;
mod view;

use glam::{Mat4, Vec3};
use vfa_backend::calibration::CameraId;
use vfa_backend::{BackendError, Calibration, Capture, Image, PixelFormat, Timestamp};
use vfa_geometry::render::{RenderError, RenderSettings};

pub use calibration::{
    synthetic_calibration, synthetic_calibration_json, try_synthetic_calibration, SYNTHETIC_SERIAL,
};
pub use color::Lighting;
pub use depth::{DepthModel, Hexagon};
pub use host_clock::host_now_ns;
pub use scene::{Room, RoomLayout};

use color::ColorPipeline;
use depth::DepthPipeline;
use rng::{hash, Rng};
use scene::Scene;
use view::{extrinsics_to_mat4_m, LensView};

use crate::frame::ActorFrame;

/// The device's frame period at 30 fps, microseconds.
pub const FRAME_PERIOD_30FPS_US: u64 = 33_333;

#[derive(Debug, thiserror::Error)]
pub enum SensorError {
    #[error("synthetic sensor calibration: {0}")]
    Calibration(String),
    #[error("synthetic sensor render: {0}")]
    Render(#[from] RenderError),
    #[error("synthetic colour JPEG encoding: {0}")]
    Jpeg(String),
    #[error("synthetic sensor: {0}")]
    Worker(String),
    #[error("synthetic sensor image: {0}")]
    Image(#[from] BackendError),
}

/// What the simulator produces besides the defaults (all on).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorOptions {
    pub frame_period_us: u64,
    pub with_ir: bool,
    pub depth: DepthModel,
    pub hexagon: Hexagon,
}

impl Default for SensorOptions {
    fn default() -> Self {
        SensorOptions {
            frame_period_us: FRAME_PERIOD_30FPS_US,
            with_ir: true,
            depth: DepthModel::default(),
            hexagon: Hexagon::default(),
        }
    }
}

/// Where the time of the last capture went, milliseconds.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CaptureTimings {
    pub render_ms: f64,
    pub shade_ms: f64,
    pub resample_ms: f64,
    pub jpeg_ms: f64,
    /// Depth render + measurement, on its own thread in parallel with the colour stages.
    pub depth_ms: f64,
}

fn ms_since(start: &mut std::time::Instant) -> f64 {
    let now = std::time::Instant::now();
    let ms = now.duration_since(*start).as_secs_f64() * 1000.0;
    *start = now;
    ms
}

/// A simulated Azure Kinect looking at an actor in a room.
pub struct KinectSimulator {
    timings: CaptureTimings,
    calibration: Calibration,
    seed: u64,
    options: SensorOptions,
    room: Room,
    scene: Scene,
    color: ColorPipeline,
    depth: DepthPipeline,
    render_settings: RenderSettings,
}

impl std::fmt::Debug for KinectSimulator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("KinectSimulator")
            .field("seed", &self.seed)
            .field("options", &self.options)
            .finish()
    }
}

impl KinectSimulator {
    pub fn new(calibration: Calibration, seed: u64) -> Result<KinectSimulator, SensorError> {
        KinectSimulator::with_options(calibration, seed, SensorOptions::default())
    }

    pub fn with_options(
        calibration: Calibration,
        seed: u64,
        options: SensorOptions,
    ) -> Result<KinectSimulator, SensorError> {
        let depth_from_color =
            extrinsics_to_mat4_m(&calibration.extrinsics(CameraId::Color, CameraId::Depth));
        let color_view = LensView::new(&calibration.color.intrinsics, Mat4::IDENTITY, "colour")?;
        let depth_view = LensView::new(&calibration.depth.intrinsics, depth_from_color, "depth")?;
        let room = Room::new(hash(&[seed, 0x0000_B00D]));
        let render_settings = RenderSettings::default();
        // The room is static: both pipelines render it here, once, and only the actor per frame.
        let color = ColorPipeline::new(color_view, &room, &render_settings)?;
        let depth = DepthPipeline::new(
            depth_view,
            options.depth,
            options.hexagon,
            &room,
            &render_settings,
        )?;
        Ok(KinectSimulator {
            calibration,
            seed,
            options,
            room,
            scene: Scene::default(),
            color,
            depth,
            render_settings,
            timings: CaptureTimings::default(),
        })
    }

    /// Stage timings of the last [`Self::capture`].
    pub fn last_timings(&self) -> CaptureTimings {
        self.timings
    }

    pub fn calibration(&self) -> &Calibration {
        &self.calibration
    }

    pub fn room(&self) -> &Room {
        &self.room
    }

    pub fn options(&self) -> &SensorOptions {
        &self.options
    }

    /// Colour lighting, e.g. to vary it per take.
    pub fn set_lighting(&mut self, lighting: Lighting) {
        self.color.lighting = lighting;
    }

    /// The device timestamp of frame `index`, nanoseconds (frame 0 at 0; colour and depth share it).
    pub fn device_timestamp_ns(&self, index: u64) -> u64 {
        index
            .saturating_mul(self.options.frame_period_us)
            .saturating_mul(1000)
    }

    /// Renders frame `index` of the take: colour (MJPEG), depth (Depth16) and, if enabled, IR (Ir16).
    /// The colour and depth cameras are simulated on two threads.
    pub fn capture(&mut self, frame: &ActorFrame, index: u64) -> Result<Capture, SensorError> {
        let mut clock = std::time::Instant::now();
        self.scene.rebuild(frame, &self.room);
        let (scene, room, settings) = (&self.scene, &self.room, &self.render_settings);
        let (color, depth) = (&mut self.color, &mut self.depth);
        let timings = &mut self.timings;
        let mut color_rng = Rng::new(hash(&[self.seed, index, 1]));
        let mut depth_rng = Rng::new(hash(&[self.seed, index, 2]));
        let (jpeg, measured) = std::thread::scope(|threads| {
            let depth_job = threads.spawn(move || -> Result<f64, SensorError> {
                let mut clock = std::time::Instant::now();
                depth.layers.render_actor(scene, &depth.view, settings)?;
                depth.measure(scene, frame, room, &mut depth_rng);
                Ok(ms_since(&mut clock))
            });
            let jpeg = (|| -> Result<Vec<u8>, SensorError> {
                color.layers.render_actor(scene, &color.view, settings)?;
                timings.render_ms = ms_since(&mut clock);
                color.shade(scene, frame, room);
                timings.shade_ms = ms_since(&mut clock);
                color.resample(&mut color_rng);
                timings.resample_ms = ms_since(&mut clock);
                let jpeg = color.encode_jpeg()?;
                timings.jpeg_ms = ms_since(&mut clock);
                Ok(jpeg)
            })();
            let measured = depth_job.join().map_err(|_| {
                SensorError::Worker("the depth simulation thread panicked".to_owned())
            });
            (jpeg, measured)
        });
        let jpeg = jpeg?;
        let depth_ms = measured??;
        self.timings.depth_ms = depth_ms;

        let timestamp = Timestamp {
            device_ns: self.device_timestamp_ns(index),
            host_ns: host_now_ns(),
        };
        let (cw, ch) = (self.color.view.width, self.color.view.height);
        let (dw, dh) = (self.depth.view.width, self.depth.view.height);
        Ok(Capture {
            color: Some(Image::new(PixelFormat::Mjpeg, cw, ch, jpeg, timestamp)?),
            depth: Some(Image::from_u16(
                PixelFormat::Depth16,
                dw,
                dh,
                &self.depth.depth_mm,
                timestamp,
            )?),
            ir: if self.options.with_ir {
                Some(Image::from_u16(
                    PixelFormat::Ir16,
                    dw,
                    dh,
                    &self.depth.ir,
                    timestamp,
                )?)
            } else {
                None
            },
            imu: Vec::new(),
        })
    }

    /// Whether points of the colour camera frame (metres) were visible in the last [`Self::capture`]'s
    /// colour image: inside the image (through the lens) and not behind the rendered surface by more than
    /// `tolerance_m` (z-buffer test on the colour render).
    pub fn color_visibility(&self, points_color_m: &[Vec3], tolerance_m: f32) -> Vec<bool> {
        let intrinsics = &self.calibration.color.intrinsics;
        let view = &self.color.view;
        let view_layers = &self.color.layers;
        points_color_m
            .iter()
            .map(|p| {
                let Some(px) = intrinsics.project([p.x * 1000.0, p.y * 1000.0, p.z * 1000.0])
                else {
                    return false;
                };
                let inside = px[0] >= -0.5
                    && px[1] >= -0.5
                    && px[0] < intrinsics.width as f32 - 0.5
                    && px[1] < intrinsics.height as f32 - 0.5;
                let Some(k) = view.nearest_index([p.x / p.z, p.y / p.z]) else {
                    return false;
                };
                let surface = view_layers.depth_at(k);
                inside && surface > 0.0 && p.z <= surface + tolerance_m
            })
            .collect()
    }
}
