//! `vfad export-frames --aligned`: the face front-end's output for each frame, as pictures people check.
//!
//! Per frame: `_aligned_color.png` (the crop as the network sees it, background black), `_aligned_depth.png`
//! (the normalised depth plane, near = bright, background black), `_aligned_landmarks.png` (the crop with the
//! landmarks in crop coordinates drawn on it) and one line of text.

use std::path::Path;

use anyhow::Context;
use vfa_backend::Calibration;

use crate::cli::ExportFramesArgs;
use crate::color::RgbImage;
use crate::face::overlay::draw_landmark_points;
use crate::face::{AlignParams, Aligner, DetectorParams, FaceModelFiles, FaceModels, FaceTracker};
use crate::frames::AlignedFrame;
use crate::viz::{write_rgb_png, Canvas};

pub struct AlignedExport {
    aligner: Aligner,
    frames: u64,
    faces: u64,
}

/// The normalised depth plane as grey: d = +1 (near) white, −1 (far / background) black.
pub fn depth_plane_rgb8(frame: &AlignedFrame) -> Vec<u8> {
    frame.plane(3).iter().flat_map(|&d| [((d + 1.0) * 127.5).round().clamp(0.0, 255.0) as u8; 3]).collect()
}

fn landmarks_picture(frame: &AlignedFrame) -> Vec<u8> {
    let mut rgb = frame.color_rgb8();
    let size = frame.size as usize;
    if let (Some(points), Some(mut canvas)) = (&frame.landmarks, Canvas::new(&mut rgb, size, size, size)) {
        draw_landmark_points(&mut canvas, points, 1);
    }
    rgb
}

impl AlignedExport {
    pub fn new(args: &ExportFramesArgs, calibration: &Calibration) -> anyhow::Result<AlignedExport> {
        let runtime = super::open_runtime(&args.inference)?;
        let models = FaceModels::open(&runtime, &FaceModelFiles::default(), DetectorParams::default())?;
        let params = AlignParams { size: args.size.max(16), ..AlignParams::default() };
        Ok(AlignedExport { aligner: Aligner::new(calibration, FaceTracker::new(models), params), frames: 0, faces: 0 })
    }

    /// Aligns one frame, writes its pictures under `stem`, prints a line; returns the number of files written.
    pub fn write(
        &mut self,
        stem: &Path,
        index: u64,
        timestamp_ns: u64,
        color: &RgbImage,
        depth_mm: Option<&[u16]>,
    ) -> anyhow::Result<usize> {
        let frame = self
            .aligner
            .align(index, timestamp_ns, color, depth_mm)
            .with_context(|| format!("capture {index}: alignment"))?;
        self.frames += 1;
        self.faces += u64::from(frame.quality.face_found);
        let size = frame.size;
        let with = |suffix: &str| super::export_frames::with_suffix(stem, suffix);
        write_rgb_png(&with("aligned_color.png"), size, size, &frame.color_rgb8())?;
        write_rgb_png(&with("aligned_depth.png"), size, size, &depth_plane_rgb8(&frame))?;
        write_rgb_png(&with("aligned_landmarks.png"), size, size, &landmarks_picture(&frame))?;
        match (&frame.crop, frame.quality.face_found) {
            (_, true) | (Some(_), false) => {
                let crop = frame.crop.map_or_else(String::new, |c| {
                    format!(" crop ({:.0}, {:.0}) side {:.0} px", c.origin.x, c.origin.y, c.side)
                });
                let depth = frame.depth.map_or_else(|| " no depth".to_string(), |d| {
                    format!(" depth window {:.0}–{:.0} mm", d.near_mm, d.far_mm)
                });
                println!(
                    "capture {index}: {}{crop}{depth}, foreground {:.0} %{}",
                    if frame.quality.face_found { "face" } else { "no face (crop kept)" },
                    100.0 * frame.quality.foreground,
                    if frame.quality.locked_here { ", crop locked here" } else { "" }
                );
            }
            (None, false) => println!("capture {index}: no face"),
        }
        Ok(3)
    }

    pub fn summary(&self) -> String {
        format!("aligned {} frames, face found in {}", self.frames, self.faces)
    }
}
