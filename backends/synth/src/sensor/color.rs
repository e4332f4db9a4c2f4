//! The colour camera: shade the pinhole render (albedo × simple lights), resample it through the lens
//! (bilinear, with vignetting), add sensor noise, encode sRGB and JPEG like the device's MJPEG stream.

use glam::{Vec2, Vec3};
use vfa_geometry::render::{RenderSettings, BACKGROUND};

use super::layers::{Layers, Window};
use super::rng::Rng;
use super::scene::{albedo, Material, Room, Scene};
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

/// One output pixel's bilinear taps into the pinhole image, weights premultiplied by the vignetting gain.
#[derive(Debug, Clone, Copy)]
struct Tap {
    /// Index of the top-left tap; `u32::MAX` = no ray (black).
    index: u32,
    /// Weights of the taps (top-left, top-right, bottom-left, bottom-right).
    weights: [f32; 4],
}

/// The colour pipeline's per-camera tables and scratch buffers.
#[derive(Debug, Clone)]
pub struct ColorPipeline {
    pub view: LensView,
    /// The room rendered once, the actor per frame.
    pub layers: Layers,
    taps: Vec<Tap>,
    /// This frame's linear radiance per pinhole pixel: `room_shaded` outside the actor's window.
    shaded: Vec<[f32; 3]>,
    /// The room's radiance under `room_lighting` (the room is static; only the lighting can change it).
    room_shaded: Vec<[f32; 3]>,
    room_lighting: Option<Lighting>,
    /// The actor window written into `shaded` by the last frame (restored from `room_shaded` next frame).
    dirty: Option<Window>,
    rgb: Vec<u8>,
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

/// Radiance of a surface point: albedo × (ambient + key + fill), two-sided.
#[allow(clippy::too_many_arguments)] // the surface's attribute arrays, kept apart for the two layers
fn radiance(
    positions: &[Vec3],
    normals: &[Vec3],
    uvs: &[Vec2],
    tri: [u32; 3],
    b: [f32; 3],
    material: Material,
    frame: &ActorFrame,
    room: &Room,
    light: &Lighting,
) -> [f32; 3] {
    let [i0, i1, i2] = tri.map(|k| k as usize);
    let (Some(&p0), Some(&p1), Some(&p2)) =
        (positions.get(i0), positions.get(i1), positions.get(i2))
    else {
        return [0.0; 3];
    };
    let attr2 = |v: &[Vec2], k: usize| v.get(k).copied().unwrap_or(Vec2::ZERO);
    let attr3 = |v: &[Vec3], k: usize| v.get(k).copied().unwrap_or(Vec3::ZERO);
    let b = Vec3::from(b);
    let uv: Vec2 = attr2(uvs, i0) * b.x + attr2(uvs, i1) * b.y + attr2(uvs, i2) * b.z;
    let p = p0 * b.x + p1 * b.y + p2 * b.z;
    let mut n = (attr3(normals, i0) * b.x + attr3(normals, i1) * b.y + attr3(normals, i2) * b.z)
        .normalize_or_zero();
    // Two-sided: shade the side the camera sees.
    if n.dot(-p) < 0.0 {
        n = -n;
    }
    let irradiance = light.ambient
        + light.key.1 * n.dot(light.key.0).max(0.0)
        + light.fill.1 * n.dot(light.fill.0).max(0.0);
    let a = albedo(material, uv, frame, room);
    (a * irradiance * light.exposure).to_array()
}

impl ColorPipeline {
    pub fn new(
        view: LensView,
        room: &Room,
        settings: &RenderSettings,
    ) -> Result<ColorPipeline, SensorError> {
        let (pw, ph) = (view.pinhole.width as usize, view.pinhole.height as usize);
        let layers = Layers::new(room, &view.pinhole, settings)?;
        // Vignetting: cos⁴-like fall-off, about −20 % in the image corners.
        let taps = view
            .rays
            .iter()
            .map(|&ray| {
                let [x, y] = view.pinhole_coords(ray);
                if !(x.is_finite() && y.is_finite()) {
                    return Tap {
                        index: u32::MAX,
                        weights: [0.0; 4],
                    };
                }
                let (x0, y0) = (
                    x.floor().clamp(0.0, (pw - 2) as f32),
                    y.floor().clamp(0.0, (ph - 2) as f32),
                );
                let r2 = ray[0] * ray[0] + ray[1] * ray[1];
                let gain = 1.0 / (1.0 + 0.15 * r2).powi(2);
                let (wx, wy) = ((x - x0).clamp(0.0, 1.0), (y - y0).clamp(0.0, 1.0));
                Tap {
                    index: (y0 as usize * pw + x0 as usize) as u32,
                    weights: [
                        (1.0 - wx) * (1.0 - wy) * gain,
                        wx * (1.0 - wy) * gain,
                        (1.0 - wx) * wy * gain,
                        wx * wy * gain,
                    ],
                }
            })
            .collect();
        let srgb_lut = (0..SRGB_LUT_SIZE)
            .map(|i| {
                (255.0 * srgb_encode(i as f32 / (SRGB_LUT_SIZE - 1) as f32) + 0.5).clamp(0.0, 255.0)
                    as u8
            })
            .collect();
        Ok(ColorPipeline {
            view,
            layers,
            taps,
            shaded: vec![[0.0; 3]; pw * ph],
            room_shaded: vec![[0.0; 3]; pw * ph],
            room_lighting: None,
            dirty: None,
            rgb: Vec::new(),
            srgb_lut,
            lighting: Lighting::default(),
            noise_floor: 0.8,
            shot_noise: 0.02,
            jpeg_quality: 90,
        })
    }

    /// Shades every pinhole pixel (linear RGB radiance): the room from its cache, the actor's window anew.
    pub fn shade(&mut self, scene: &Scene, frame: &ActorFrame, room: &Room) {
        let light = self.lighting;
        let pw = self.view.pinhole.width;
        if self.room_lighting != Some(light) {
            for (k, out) in self.room_shaded.iter_mut().enumerate() {
                let t = self
                    .layers
                    .room
                    .triangle
                    .get(k)
                    .copied()
                    .unwrap_or(BACKGROUND);
                *out = match room.triangles.get(t as usize) {
                    Some(&tri) => radiance(
                        &room.positions,
                        &room.normals,
                        &room.uvs,
                        tri,
                        self.layers.room.bary.get(k).copied().unwrap_or([0.0; 3]),
                        room.materials
                            .get(t as usize)
                            .copied()
                            .unwrap_or(Material::Wall),
                        frame,
                        room,
                        &light,
                    ),
                    None => [0.0; 3],
                };
            }
            self.shaded.copy_from_slice(&self.room_shaded);
            self.room_lighting = Some(light);
        } else if let Some(dirty) = self.dirty {
            for (k, _) in dirty.rows(pw) {
                let n = dirty.width as usize;
                if let (Some(dst), Some(src)) = (
                    self.shaded.get_mut(k..k + n),
                    self.room_shaded.get(k..k + n),
                ) {
                    dst.copy_from_slice(src);
                }
            }
        }
        self.dirty = self.layers.window;
        let Some(window) = self.layers.window else {
            return;
        };
        fn head<T>(v: &[T], n: usize) -> &[T] {
            v.get(..n).unwrap_or(&[])
        }
        let n = scene.head_vertices;
        let (positions, normals) = (head(&scene.positions, n), head(&scene.normals, n));
        let uvs = head(&scene.uvs, n);
        let actor = &self.layers.actor;
        for (k0, j0) in window.rows(pw) {
            for c in 0..window.width as usize {
                let (k, j) = (k0 + c, j0 + c);
                if !self.layers.actor_wins(j, k) {
                    continue;
                }
                let t = actor.triangle.get(j).copied().unwrap_or(BACKGROUND) as usize;
                let (Some(&tri), Some(out)) = (scene.triangles.get(t), self.shaded.get_mut(k))
                else {
                    continue;
                };
                *out = radiance(
                    positions,
                    normals,
                    uvs,
                    tri,
                    actor.bary.get(j).copied().unwrap_or([0.0; 3]),
                    Material::Head,
                    frame,
                    room,
                    &light,
                );
            }
        }
    }

    /// Resamples the shaded pinhole image through the lens into 8-bit sRGB with noise.
    pub fn resample(&mut self, rng: &mut Rng) -> &[u8] {
        let pw = self.view.pinhole.width as usize;
        let lut_max = (SRGB_LUT_SIZE - 1) as f32;
        // Noise σ per 8-bit level: read noise plus shot noise whose variance grows with the level.
        let mut sigma_lut = [0.0f32; 256];
        for (level, sigma) in sigma_lut.iter_mut().enumerate() {
            *sigma = (self.noise_floor * self.noise_floor + self.shot_noise * level as f32).sqrt();
        }
        let srgb_lut = &self.srgb_lut;
        let shaded = &self.shaded;
        self.rgb.clear();
        self.rgb.resize(self.taps.len() * 3, 0);
        for (tap, out) in self.taps.iter().zip(self.rgb.chunks_exact_mut(3)) {
            let i = tap.index as usize;
            // The four taps: one bounds check for both rows (`index` = MAX never fits).
            let Some(quad) = shaded.get(i..i + pw + 2) else {
                continue;
            };
            let [w00, w10, w01, w11] = tap.weights;
            let (a, b, c, d) = (quad[0], quad[1], quad[pw], quad[pw + 1]);
            for ch in 0..3 {
                let linear = a[ch] * w00 + b[ch] * w10 + c[ch] * w01 + d[ch] * w11;
                // In [0, lut_max] before the truncating cast (NaN casts to 0).
                let level = srgb_lut
                    .get((linear.clamp(0.0, 1.0) * lut_max) as usize)
                    .copied()
                    .unwrap_or(0);
                let sigma = sigma_lut[usize::from(level)];
                let v = (f32::from(level) + sigma * rng.normal_fast()).clamp(0.0, 255.0);
                // Round half up by truncation: v ≥ 0 here, and `f32::round` is a libm call on baseline x86-64.
                out[ch] = (v + 0.5) as u8;
            }
        }
        &self.rgb
    }

    /// JPEG-encodes the last [`Self::resample`]'s 8-bit RGB rows at the pipeline's quality (baseline,
    /// 4:4:4 like the previous encoder, standard tables scaled by quality).
    pub fn encode_jpeg(&self) -> Result<Vec<u8>, SensorError> {
        let (w, h) = (self.view.width, self.view.height);
        let (Ok(w16), Ok(h16)) = (u16::try_from(w), u16::try_from(h)) else {
            return Err(SensorError::Jpeg(format!(
                "{w}×{h} exceeds the JPEG limit of 65535 pixels per side"
            )));
        };
        let mut bytes = Vec::with_capacity(self.rgb.len() / 8);
        let mut encoder = jpeg_encoder::Encoder::new(&mut bytes, self.jpeg_quality);
        encoder.set_sampling_factor(jpeg_encoder::SamplingFactor::F_1_1);
        encoder
            .encode(&self.rgb, w16, h16, jpeg_encoder::ColorType::Rgb)
            .map_err(|e| SensorError::Jpeg(e.to_string()))?;
        Ok(bytes)
    }
}
