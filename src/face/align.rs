//! Alignment: one capture (decoded colour + raw depth) → the [`AlignedFrame`] the network eats.
//!
//! Follows VFA's preprocessing (shared/notes/network.md § VFA preprocessing; the dataset script crops the box
//! of the first frame's landmarks for the whole video) with the changes a live system needs:
//! - **Stable crop**: the crop square and the depth window are locked on the neutral frame (the first frame
//!   with a face, or after [`Aligner::relock`]) and kept, so head motion stays visible in the frames instead of
//!   being cancelled by re-centring. When the face has left the crop (fewer than `min_inside` of the
//!   landmarks inside) for `relock_after` frames in a row, the aligner locks again and flags that frame.
//! - **Depth**: registered onto colour with the device's camera model (libk4a's method), sampled at the
//!   nearest pixel (depth is never blended across an edge), mapped with a fixed metric window around the
//!   neutral face ([`DepthNormalization`]); background = no depth or beyond the window's far end, exactly −1 in
//!   all four planes.
//! - **Colour**: bilinear resampling of the crop, `c/255·2 − 1` on the foreground.

use glam::{Vec2, Vec3};
use vfa_backend::calibration::{ColorRegion, DepthToColor};
use vfa_backend::Calibration;

use super::crop::{sample_rect, Border, RotatedRect};
use super::tracker::{FaceObservation, FaceTracker};
use super::FaceError;
use crate::color::RgbImage;
use crate::frames::{AlignedFrame, AlignedQuality, CropBox, DepthNormalization};

/// How crops are chosen and normalised. The defaults suit a seated performer at 0.5–1.5 m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlignParams {
    /// Side of the square crop fed to the network (from the model manifest).
    pub size: u32,
    /// Crop side as a multiple of the neutral face's landmark box (its longer side): leaves room for the
    /// head to move and turn inside the locked crop.
    pub crop_scale: f32,
    /// The depth window reaches this far in front of and behind the neutral face's median landmark depth.
    pub depth_half_range_mm: f32,
    /// A face counts as framed when at least this share of its landmarks is inside the crop.
    pub min_inside: f32,
    /// Consecutive badly framed frames after which the crop is locked again.
    pub relock_after: u32,
}

impl Default for AlignParams {
    fn default() -> Self {
        AlignParams { size: 256, crop_scale: 1.6, depth_half_range_mm: 150.0, min_inside: 0.9, relock_after: 15 }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Lock {
    crop: CropBox,
    depth: Option<DepthNormalization>,
}

/// Colour pixels covering a crop, clamped to the frame: where depth needs registering.
fn region_covering(crop: &CropBox, frame_width: u32, frame_height: u32) -> Option<ColorRegion> {
    let x0 = crop.origin.x.floor().max(0.0) as u32;
    let y0 = crop.origin.y.floor().max(0.0) as u32;
    let x1 = ((crop.origin.x + crop.side).ceil().max(0.0) as u32).min(frame_width);
    let y1 = ((crop.origin.y + crop.side).ceil().max(0.0) as u32).min(frame_height);
    // `then`, not `then_some`: the subtraction must not run when the window is empty.
    (x1 > x0 && y1 > y0).then(|| ColorRegion { x0, y0, width: x1 - x0, height: y1 - y0 })
}

/// Registered depth for one window of the colour frame.
struct DepthWindow<'a> {
    window: ColorRegion,
    depth_mm: &'a [u16],
}

impl DepthWindow<'_> {
    /// Depth at the colour pixel containing `p` (nearest), 0 when none.
    fn at(&self, p: Vec2) -> u16 {
        if p.x < 0.0 || p.y < 0.0 {
            return 0;
        }
        let (x, y) = (p.x as u32, p.y as u32);
        let w = self.window;
        if x < w.x0 || y < w.y0 || x >= w.x0 + w.width || y >= w.y0 + w.height {
            return 0;
        }
        let i = (y - w.y0) as usize * w.width as usize + (x - w.x0) as usize;
        self.depth_mm.get(i).copied().unwrap_or(0)
    }
}

fn crop_around(landmarks: &[Vec3], scale: f32) -> Option<CropBox> {
    let mut min = Vec2::splat(f32::INFINITY);
    let mut max = Vec2::splat(f32::NEG_INFINITY);
    for p in landmarks {
        min = min.min(p.truncate());
        max = max.max(p.truncate());
    }
    let size = max - min;
    if !(size.x > 0.0 && size.y > 0.0 && size.is_finite()) {
        return None;
    }
    let side = size.max_element() * scale;
    Some(CropBox { origin: (min + max) * 0.5 - Vec2::splat(side / 2.0), side })
}

fn median_depth_at(landmarks: &[Vec3], depth: &DepthWindow<'_>) -> Option<f32> {
    let mut values: Vec<u16> = landmarks.iter().map(|p| depth.at(p.truncate())).filter(|&d| d > 0).collect();
    // Too few valid samples (a face over a depth hole) cannot place a window; colour still aligns.
    if values.len() < landmarks.len() / 4 {
        return None;
    }
    let mid = values.len() / 2;
    let (_, median, _) = values.select_nth_unstable(mid);
    Some(f32::from(*median))
}

fn inside_share(landmarks: &[Vec3], crop: &CropBox) -> f32 {
    if landmarks.is_empty() {
        return 0.0;
    }
    landmarks.iter().filter(|p| crop.contains(p.truncate())).count() as f32 / landmarks.len() as f32
}

/// Turns captures into aligned frames, following one face.
pub struct Aligner {
    tracker: FaceTracker,
    registration: Option<DepthToColor>,
    params: AlignParams,
    lock: Option<Lock>,
    badly_framed: u32,
    registered: Vec<u16>,
    color_plane: Vec<f32>,
}

impl Aligner {
    /// `calibration` places depth on colour; a calibration without a usable colour camera aligns colour only.
    pub fn new(calibration: &Calibration, tracker: FaceTracker, params: AlignParams) -> Aligner {
        let registration = match DepthToColor::new(calibration) {
            Ok(r) => Some(r),
            Err(e) => {
                log::warn!("no depth → colour registration ({e}); aligned frames will have no depth");
                None
            }
        };
        Aligner { tracker, registration, params, lock: None, badly_framed: 0, registered: Vec::new(), color_plane: Vec::new() }
    }

    pub fn params(&self) -> &AlignParams {
        &self.params
    }

    /// Take the next frame with a face as the new neutral frame (crop and depth window).
    pub fn relock(&mut self) {
        self.lock = None;
        self.badly_framed = 0;
    }

    pub fn tracker_mut(&mut self) -> &mut FaceTracker {
        &mut self.tracker
    }

    /// Registers depth onto the crop's window of the colour image only (4–5 ms for a 400² window instead of
    /// ~12 ms for the whole 720p frame).
    fn register(&mut self, depth_mm: &[u16], region: ColorRegion) -> Result<(), FaceError> {
        let Some(registration) = &self.registration else {
            self.registered.clear();
            return Ok(());
        };
        registration
            .register_region_into(depth_mm, region, &mut self.registered)
            .map_err(|e| FaceError::Depth(e.to_string()))
    }

    /// Aligns one capture. `depth_mm` is the raw depth image (the calibration's depth mode), if the capture had one.
    pub fn align(
        &mut self,
        frame_id: u64,
        timestamp_ns: u64,
        color: &RgbImage,
        depth_mm: Option<&[u16]>,
    ) -> Result<AlignedFrame, FaceError> {
        if let Some(registration) = &self.registration {
            let (w, h) = registration.color_size();
            if (color.width, color.height) != (w, h) {
                return Err(FaceError::Depth(format!(
                    "colour image is {}×{} but the calibration's colour camera is {w}×{h}",
                    color.width, color.height
                )));
            }
        }
        let observation = self.tracker.observe(color)?;
        let mut locked_here = false;
        if let Some(face) = &observation {
            let framed = self.lock.is_some_and(|l| inside_share(&face.landmarks.points, &l.crop) >= self.params.min_inside);
            self.badly_framed = if framed || self.lock.is_none() { 0 } else { self.badly_framed + 1 };
            if self.lock.is_none() || self.badly_framed >= self.params.relock_after {
                if self.lock.is_some() {
                    log::info!("frame {frame_id}: face left the crop for {} frames; locking a new crop", self.badly_framed);
                }
                self.lock = crop_around(&face.landmarks.points, self.params.crop_scale).map(|crop| Lock { crop, depth: None });
                self.badly_framed = 0;
                locked_here = self.lock.is_some();
            }
        }
        let size = self.params.size;
        let Some(mut lock) = self.lock else {
            return Ok(background_frame(frame_id, timestamp_ns, size, depth_mm.is_some(), observation.as_ref()));
        };
        let window = region_covering(&lock.crop, color.width, color.height);
        let have_depth = match (depth_mm, window) {
            (Some(depth), Some(window)) if self.registration.is_some() => {
                self.register(depth, window)?;
                true
            }
            _ => false,
        };
        let depth_window = window.filter(|_| have_depth).map(|window| DepthWindow { window, depth_mm: &self.registered });
        if locked_here {
            if let (Some(face), Some(depth)) = (&observation, &depth_window) {
                lock.depth = median_depth_at(&face.landmarks.points, depth).map(|median| DepthNormalization {
                    near_mm: median - self.params.depth_half_range_mm,
                    far_mm: median + self.params.depth_half_range_mm,
                });
            }
            self.lock = Some(lock);
        }

        let n = size as usize * size as usize;
        let mut rgbd = vec![-1.0f32; 4 * n];
        let rect = RotatedRect {
            center: lock.crop.origin + Vec2::splat(lock.crop.side / 2.0),
            width: lock.crop.side,
            height: lock.crop.side,
            rotation: 0.0,
        };
        sample_rect(color, &rect, size as usize, (-1.0, 1.0), Border::Black, &mut self.color_plane);
        let mut foreground = 0usize;
        for v in 0..size {
            for u in 0..size {
                let i = v as usize * size as usize + u as usize;
                let p = lock.crop.image_from_crop(Vec2::new(u as f32 + 0.5, v as f32 + 0.5), size);
                let inside_frame = p.x >= 0.0 && p.y >= 0.0 && p.x < color.width as f32 && p.y < color.height as f32;
                if !inside_frame {
                    continue;
                }
                let depth_value = match (&depth_window, lock.depth) {
                    (Some(depth), Some(norm)) => {
                        let z = f32::from(depth.at(p));
                        if z <= 0.0 || z > norm.far_mm {
                            continue; // background: no depth, or behind the face's window
                        }
                        norm.normalize(z)
                    }
                    // No depth at all: colour only, nothing removed.
                    _ => -1.0,
                };
                foreground += 1;
                for c in 0..3 {
                    rgbd[c * n + i] = self.color_plane[3 * i + c];
                }
                rgbd[3 * n + i] = depth_value;
            }
        }

        let landmarks = observation.as_ref().map(|face| {
            let scale = size as f32 / lock.crop.side;
            face.landmarks
                .points
                .iter()
                .map(|p| {
                    let xy = lock.crop.crop_from_image(p.truncate(), size);
                    Vec3::new(xy.x, xy.y, p.z * scale)
                })
                .collect()
        });
        Ok(AlignedFrame {
            frame_id,
            timestamp_ns,
            size,
            rgbd,
            crop: Some(lock.crop),
            depth: lock.depth.filter(|_| have_depth),
            landmarks,
            blendshapes: observation.as_ref().map(|f| f.blendshapes.scores),
            quality: AlignedQuality {
                face_found: observation.is_some(),
                depth_present: have_depth && lock.depth.is_some(),
                locked_here,
                landmarks_inside: observation.as_ref().map_or(0.0, |f| inside_share(&f.landmarks.points, &lock.crop)),
                foreground: foreground as f32 / n as f32,
            },
        })
    }
}

fn background_frame(
    frame_id: u64,
    timestamp_ns: u64,
    size: u32,
    depth_present: bool,
    observation: Option<&FaceObservation>,
) -> AlignedFrame {
    let n = size as usize * size as usize;
    AlignedFrame {
        frame_id,
        timestamp_ns,
        size,
        rgbd: vec![-1.0; 4 * n],
        crop: None,
        depth: None,
        landmarks: None,
        blendshapes: None,
        quality: AlignedQuality { face_found: observation.is_some(), depth_present, ..AlignedQuality::default() },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crop_is_a_scaled_square_around_the_landmarks() {
        let points = vec![Vec3::new(100.0, 200.0, 0.0), Vec3::new(180.0, 300.0, 0.0)];
        let crop = crop_around(&points, 1.5).unwrap();
        assert_eq!(crop.side, 150.0);
        assert_eq!(crop.origin, Vec2::new(140.0 - 75.0, 250.0 - 75.0));
        assert!(crop_around(&[Vec3::ZERO], 1.5).is_none());
    }

    #[test]
    fn depth_window_reads_nearest_pixels_and_zero_outside() {
        let window = ColorRegion { x0: 10, y0: 20, width: 2, height: 2 };
        let depth = DepthWindow { window, depth_mm: &[1, 2, 3, 4] };
        assert_eq!(depth.at(Vec2::new(10.9, 20.1)), 1);
        assert_eq!(depth.at(Vec2::new(11.5, 21.5)), 4);
        assert_eq!(depth.at(Vec2::new(12.0, 20.0)), 0);
        assert_eq!(depth.at(Vec2::new(-1.0, 20.0)), 0);
    }

    #[test]
    fn median_needs_enough_valid_samples() {
        let window = ColorRegion { x0: 0, y0: 0, width: 4, height: 1 };
        let depth = DepthWindow { window, depth_mm: &[500, 0, 700, 600] };
        let points: Vec<Vec3> = (0..4).map(|x| Vec3::new(x as f32 + 0.5, 0.5, 0.0)).collect();
        assert_eq!(median_depth_at(&points, &depth), Some(600.0));
        let empty = DepthWindow { window, depth_mm: &[0, 0, 0, 0] };
        assert_eq!(median_depth_at(&points, &empty), None);
    }

    #[test]
    fn crop_region_is_clamped_to_the_frame() {
        let crop = CropBox { origin: Vec2::new(-10.5, 5.2), side: 100.0 };
        assert_eq!(region_covering(&crop, 64, 48), Some(ColorRegion { x0: 0, y0: 5, width: 64, height: 43 }));
        let outside = CropBox { origin: Vec2::new(100.0, 100.0), side: 10.0 };
        assert_eq!(region_covering(&outside, 64, 48), None);
    }
}
