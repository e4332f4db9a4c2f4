//! The colour camera: shade the pinhole render (albedo × simple lights), resample it through the lens
//! (bilinear, with vignetting), add sensor noise, encode sRGB and JPEG like the device's MJPEG stream.

use glam::{Vec2, Vec3};
use vfa_geometry::render::RenderOutput;

use super::rng::Rng;
use super::scene::{albedo, Room, Scene};
use super::view::LensView;
use super::SensorError;
use crate::frame::ActorFrame;

/// Lighting in the colour camera frame (OpenCV: y down, so "up" is −y; the camera is at the origin).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lighting {
    pub ambient: f32,
    /// Directions towards the lights and their intensities.
    pub key: (Vec3, f32),
    pub fill: (Vec3, f32),
    /// Gain applied before the sRGB curve (exposure).
    pub exposure: f32,
}

impl Default for Lighting {
    fn default() -> Self {
        Lighting {
            ambient: 0.22,
            key: (Vec3::new(-0.45, -0.55, -0.70).normalize(), 0.85),
            fill: (Vec3::new(0.60, -0.10, -0.80).normalize(), 0.30),
            exposure: 0.85,
        }
    }
}

/// One output pixel's bilinear taps into the pinhole image.
#[derive(Debug, Clone, Copy)]
struct Tap {
    /// Index of the top-left tap; `u32::MAX` = no ray (black).
    index: u32,
    wx: f32,
    wy: f32,
    /// Vignetting gain.
    gain: f32,
}

/// The colour pipeline's per-camera tables and scratch buffers.
#[derive(Debug, Clone)]
pub struct ColorPipeline {
    pub view: LensView,
    taps: Vec<Tap>,
    shaded: Vec<[f32; 3]>,
    srgb_lut: Vec<u8>,
    pub lighting: Lighting,
    /// Read noise in 8-bit levels, and the shot-noise factor (σ² grows with the level).
    pub noise_floor: f32,
    pub shot_noise: f32,
    pub jpeg_quality: u8,
}

const SRGB_LUT_SIZE: usize = 4096;

fn srgb_encode(linear: f32) -> f32 {
    if linear <= 0.003_130_8 {
        12.92 * linear
    } else {
        1.055 * linear.powf(1.0 / 2.4) - 0.055
    }
}

impl ColorPipeline {
    pub fn new(view: LensView) -> ColorPipeline {
        let (pw, ph) = (view.pinhole.width as usize, view.pinhole.height as usize);
        // Vignetting: cos⁴-like fall-off, about −20 % in the image corners.
        let taps = view
            .rays
            .iter()
            .map(|&ray| {
                let [x, y] = view.pinhole_coords(ray);
                if !(x.is_finite() && y.is_finite()) {
                    return Tap {
                        index: u32::MAX,
                        wx: 0.0,
                        wy: 0.0,
                        gain: 0.0,
                    };
                }
                let (x0, y0) = (
                    x.floor().clamp(0.0, (pw - 2) as f32),
                    y.floor().clamp(0.0, (ph - 2) as f32),
                );
                let r2 = ray[0] * ray[0] + ray[1] * ray[1];
                Tap {
                    index: (y0 as usize * pw + x0 as usize) as u32,
                    wx: (x - x0).clamp(0.0, 1.0),
                    wy: (y - y0).clamp(0.0, 1.0),
                    gain: 1.0 / (1.0 + 0.15 * r2).powi(2),
                }
            })
            .collect();
        let srgb_lut = (0..SRGB_LUT_SIZE)
            .map(|i| {
                (255.0 * srgb_encode(i as f32 / (SRGB_LUT_SIZE - 1) as f32) + 0.5).clamp(0.0, 255.0)
                    as u8
            })
            .collect();
        ColorPipeline {
            view,
            taps,
            shaded: vec![[0.0; 3]; pw * ph],
            srgb_lut,
            lighting: Lighting::default(),
            noise_floor: 0.8,
            shot_noise: 0.02,
            jpeg_quality: 90,
        }
    }

    /// Shades every pinhole pixel of `render` (linear RGB radiance).
    pub fn shade(&mut self, render: &RenderOutput, scene: &Scene, frame: &ActorFrame, room: &Room) {
        let light = self.lighting;
        for (i, out) in self.shaded.iter_mut().enumerate() {
            let t = render.triangle.get(i).copied().unwrap_or(u32::MAX) as usize;
            let Some(tri) = scene.triangles.get(t) else {
                *out = [0.0; 3];
                continue;
            };
            let b = Vec3::from(render.bary.get(i).copied().unwrap_or([0.0; 3]));
            let [i0, i1, i2] = tri.map(|k| k as usize);
            let uv: Vec2 = scene.uvs[i0] * b.x + scene.uvs[i1] * b.y + scene.uvs[i2] * b.z;
            let p =
                scene.positions[i0] * b.x + scene.positions[i1] * b.y + scene.positions[i2] * b.z;
            let mut n =
                (scene.normals[i0] * b.x + scene.normals[i1] * b.y + scene.normals[i2] * b.z)
                    .normalize_or_zero();
            // Two-sided: shade the side the camera sees.
            if n.dot(-p) < 0.0 {
                n = -n;
            }
            let irradiance = light.ambient
                + light.key.1 * n.dot(light.key.0).max(0.0)
                + light.fill.1 * n.dot(light.fill.0).max(0.0);
            let a = albedo(scene.material(t, room), uv, frame, room);
            *out = (a * irradiance * light.exposure).to_array();
        }
    }

    /// Resamples the shaded pinhole image through the lens into 8-bit sRGB with noise.
    pub fn resample(&self, rng: &mut Rng) -> Vec<u8> {
        let pw = self.view.pinhole.width as usize;
        let lut_max = (SRGB_LUT_SIZE - 1) as f32;
        // Noise σ per 8-bit level: read noise plus shot noise whose variance grows with the level.
        let sigma_lut: Vec<f32> = (0..256)
            .map(|level| {
                (self.noise_floor * self.noise_floor + self.shot_noise * level as f32).sqrt()
            })
            .collect();
        let mut rgb = Vec::with_capacity(self.taps.len() * 3);
        for tap in &self.taps {
            if tap.index == u32::MAX {
                rgb.extend_from_slice(&[0, 0, 0]);
                continue;
            }
            let i = tap.index as usize;
            let at = |k: usize| Vec3::from(self.shaded.get(k).copied().unwrap_or([0.0; 3]));
            let top = at(i).lerp(at(i + 1), tap.wx);
            let bottom = at(i + pw).lerp(at(i + pw + 1), tap.wx);
            let linear = top.lerp(bottom, tap.wy) * tap.gain;
            for c in linear.to_array() {
                let level = self.srgb_lut[(c.clamp(0.0, 1.0) * lut_max) as usize];
                let sigma = sigma_lut[usize::from(level)];
                rgb.push(
                    (f32::from(level) + sigma * rng.normal_fast())
                        .round()
                        .clamp(0.0, 255.0) as u8,
                );
            }
        }
        rgb
    }

    /// JPEG-encodes 8-bit RGB rows at the pipeline's quality.
    pub fn encode_jpeg(&self, rgb: &[u8]) -> Result<Vec<u8>, SensorError> {
        let mut bytes = Vec::with_capacity(rgb.len() / 8);
        let encoder =
            image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, self.jpeg_quality);
        image::ImageEncoder::write_image(
            encoder,
            rgb,
            self.view.width,
            self.view.height,
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| SensorError::Jpeg(e.to_string()))?;
        Ok(bytes)
    }
}
