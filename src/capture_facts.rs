//! The stage that exists before the face front-end: decode colour, summarise depth, and report what a
//! capture holds. It proves the capture path end to end (backend → queue → decode) and is what
//! `vfad --backend replay` prints until later stages take over.

use std::time::Instant;

use serde::Serialize;
use vfa_backend::{Capture, Image};

use crate::color::{ColorDecoder, RgbImage};
use crate::depth_stats::{DepthStats, DepthStatsCalculator};

/// What one capture held and how long decoding it took.
#[derive(Debug, Clone, Serialize)]
pub struct CaptureFacts {
    pub index: u64,
    pub device_timestamp_ns: Option<u64>,
    pub color: Option<ImageFacts>,
    pub depth: Option<DepthStats>,
    pub ir: Option<ImageFacts>,
    pub imu_samples: usize,
    /// Why the colour image could not be decoded, if it could not (the capture is still counted).
    pub color_error: Option<String>,
    pub process_ms: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct ImageFacts {
    pub format: &'static str,
    pub width: u32,
    pub height: u32,
    pub bytes: usize,
    pub device_timestamp_ns: u64,
    /// Mean of the decoded RGB channels (colour only), a cheap check that the image is not blank.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_rgb: Option<[f32; 3]>,
}

impl ImageFacts {
    fn of(image: &Image, mean_rgb: Option<[f32; 3]>) -> ImageFacts {
        ImageFacts {
            format: image.format.name(),
            width: image.width,
            height: image.height,
            bytes: image.data.len(),
            device_timestamp_ns: image.timestamp.device_ns,
            mean_rgb,
        }
    }
}

/// Reusable state of the stage: the decoder, its output buffer and the depth histogram.
#[derive(Debug, Default)]
pub struct CaptureFactsStage {
    decoder: ColorDecoder,
    rgb: RgbImage,
    depth_stats: DepthStatsCalculator,
}

impl CaptureFactsStage {
    /// The colour image [`CaptureFactsStage::process`] decoded for this capture, for the stages after it;
    /// `None` when the capture had no colour or it did not decode.
    pub fn decoded_color(&self, facts: &CaptureFacts) -> Option<&RgbImage> {
        facts.color.as_ref().and_then(|c| c.mean_rgb).map(|_| &self.rgb)
    }

    pub fn process(&mut self, index: u64, capture: &Capture) -> CaptureFacts {
        let started = Instant::now();
        let mut color_error = None;
        let color = capture.color.as_ref().map(|image| {
            let mean_rgb = match self.decoder.decode_into(image, &mut self.rgb) {
                Ok(()) => Some(mean_rgb(&self.rgb)),
                Err(e) => {
                    color_error = Some(e.to_string());
                    None
                }
            };
            ImageFacts::of(image, mean_rgb)
        });
        let depth = capture.depth.as_ref().and_then(|image| {
            let values = image.as_u16()?;
            Some(self.depth_stats.compute(&values, image.width, image.height))
        });
        let ir = capture.ir.as_ref().map(|image| ImageFacts::of(image, None));
        CaptureFacts {
            index,
            device_timestamp_ns: capture.device_timestamp_ns(),
            color,
            depth,
            ir,
            imu_samples: capture.imu.len(),
            color_error,
            process_ms: started.elapsed().as_secs_f64() * 1e3,
        }
    }
}

fn mean_rgb(rgb: &RgbImage) -> [f32; 3] {
    let mut sum = [0u64; 3];
    for px in rgb.data.chunks_exact(3) {
        for c in 0..3 {
            sum[c] += u64::from(px[c]);
        }
    }
    let n = (rgb.data.len() / 3).max(1) as f32;
    [sum[0] as f32 / n, sum[1] as f32 / n, sum[2] as f32 / n]
}
