//! The face front-end as a pipeline stage: per capture, the aligned frame and a summary line of it.

use std::time::Instant;

use serde::Serialize;
use vfa_backend::{Calibration, Capture};

use super::align::{AlignParams, Aligner};
use super::detector::DetectorParams;
use super::tracker::{FaceModelFiles, FaceModels, FaceTracker};
use super::FaceError;
use crate::color::RgbImage;
use crate::frames::AlignedFrame;
use crate::inference::Runtime;

/// What the front-end made of one capture, for printing and JSON output.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FaceFacts {
    pub face_found: bool,
    /// Crop origin x, y and side in colour pixels, once a crop is locked.
    pub crop: Option<[f32; 3]>,
    /// The depth window's near and far ends, mm.
    pub depth_window_mm: Option<[f32; 2]>,
    pub locked_here: bool,
    pub foreground: f32,
    /// The three strongest blendshapes (name, score), `_neutral` excluded.
    pub top_blendshapes: Vec<(&'static str, f32)>,
    pub align_ms: f64,
    /// Why this capture could not be aligned (no colour, a decode or depth error); the run goes on.
    pub error: Option<String>,
}

pub struct FaceStage {
    aligner: Aligner,
    frames: u64,
    faces: u64,
    total_ms: f64,
}

fn top_blendshapes(frame: &AlignedFrame) -> Vec<(&'static str, f32)> {
    let Some(scores) = &frame.blendshapes else { return Vec::new() };
    let mut named: Vec<(&'static str, f32)> =
        super::BLENDSHAPE_NAMES.iter().copied().zip(scores.iter().copied()).skip(1).collect();
    named.sort_by(|a, b| b.1.total_cmp(&a.1));
    named.truncate(3);
    named
}

impl FaceStage {
    pub fn new(runtime: &Runtime, calibration: &Calibration, params: AlignParams) -> Result<FaceStage, FaceError> {
        let models = FaceModels::open(runtime, &FaceModelFiles::default(), DetectorParams::default())?;
        Ok(FaceStage { aligner: Aligner::new(calibration, FaceTracker::new(models), params), frames: 0, faces: 0, total_ms: 0.0 })
    }

    /// Aligns one capture whose colour decoded into `rgb` (`None` when it had no colour or did not decode).
    pub fn process(&mut self, index: u64, capture: &Capture, rgb: Option<&RgbImage>) -> FaceFacts {
        let started = Instant::now();
        let mut facts = FaceFacts {
            face_found: false,
            crop: None,
            depth_window_mm: None,
            locked_here: false,
            foreground: 0.0,
            top_blendshapes: Vec::new(),
            align_ms: 0.0,
            error: None,
        };
        let Some(rgb) = rgb else {
            facts.error = Some("no decoded colour image".into());
            return facts;
        };
        let depth = capture.depth.as_ref().and_then(|d| d.as_u16());
        let timestamp = capture.color.as_ref().map_or(0, |c| c.timestamp.device_ns);
        match self.aligner.align(index, timestamp, rgb, depth.as_deref()) {
            Ok(frame) => {
                facts.face_found = frame.quality.face_found;
                facts.crop = frame.crop.map(|c| [c.origin.x, c.origin.y, c.side]);
                facts.depth_window_mm = frame.depth.map(|d| [d.near_mm, d.far_mm]);
                facts.locked_here = frame.quality.locked_here;
                facts.foreground = frame.quality.foreground;
                facts.top_blendshapes = top_blendshapes(&frame);
            }
            Err(e) => facts.error = Some(e.to_string()),
        }
        facts.align_ms = started.elapsed().as_secs_f64() * 1e3;
        self.frames += 1;
        self.faces += u64::from(facts.face_found);
        self.total_ms += facts.align_ms;
        facts
    }

    /// (frames aligned, frames with a face, mean ms per frame)
    pub fn totals(&self) -> (u64, u64, f64) {
        (self.frames, self.faces, if self.frames == 0 { 0.0 } else { self.total_ms / self.frames as f64 })
    }
}
