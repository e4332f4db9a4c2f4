//! `vfad landmarks IMAGE…`: the face front-end on still images, for people and scripts to check it.

use std::path::{Path, PathBuf};

use anyhow::Context;
use serde::Serialize;

use crate::cli::LandmarksArgs;
use crate::color::RgbImage;
use crate::face::overlay::{draw_detection, draw_landmarks};
use crate::face::{find_face, DetectorParams, FaceModelFiles, FaceModels, StillResult};
use crate::viz::{write_rgb_png, Canvas};

/// Any PNG or JPEG (grey, RGB, RGBA, 8 or 16 bit) as RGB8.
pub fn read_rgb_image(path: &Path) -> anyhow::Result<RgbImage> {
    let decoded = image::ImageReader::open(path)
        .with_context(|| format!("cannot open {}", path.display()))?
        .with_guessed_format()
        .with_context(|| format!("cannot read {}", path.display()))?
        .decode()
        .with_context(|| format!("{}: not a readable PNG or JPEG image", path.display()))?
        .into_rgb8();
    let (width, height) = decoded.dimensions();
    Ok(RgbImage { width, height, data: decoded.into_raw() })
}

#[derive(Serialize)]
struct DetectionJson {
    score: f32,
    /// x_min, y_min, x_max, y_max in image pixels.
    r#box: [f32; 4],
    /// right eye, left eye, nose tip, mouth centre, right ear tragion, left ear tragion (subject's sides).
    keypoints: Vec<[f32; 2]>,
}

#[derive(Serialize)]
struct ImageJson<'a> {
    image: &'a Path,
    width: u32,
    height: u32,
    face_found: bool,
    detections: Vec<DetectionJson>,
    /// The landmarker's presence score for the best detection (absent when nothing was detected).
    presence: Option<f32>,
    /// 478 × [x, y, z] in image pixels (z relative, same scale), when a face was found.
    landmarks: Option<Vec<[f32; 3]>>,
    /// The 52 blendshape scores by name, when a face was found.
    blendshapes: Option<serde_json::Map<String, serde_json::Value>>,
}

fn to_json<'a>(path: &'a Path, image: &RgbImage, result: &StillResult) -> ImageJson<'a> {
    ImageJson {
        image: path,
        width: image.width,
        height: image.height,
        face_found: result.face.is_some(),
        detections: result
            .detections
            .iter()
            .map(|d| DetectionJson {
                score: d.score,
                r#box: [d.box_min.x, d.box_min.y, d.box_max.x, d.box_max.y],
                keypoints: d.keypoints.iter().map(|k| [k.x, k.y]).collect(),
            })
            .collect(),
        presence: result.presence,
        landmarks: result.face.as_ref().map(|f| f.landmarks.points.iter().map(|p| p.to_array()).collect()),
        blendshapes: result.face.as_ref().map(|f| {
            f.blendshapes.named().map(|(name, score)| (name.to_string(), serde_json::json!(score))).collect()
        }),
    }
}

fn print_text(path: &Path, image: &RgbImage, result: &StillResult) {
    let Some(face) = &result.face else {
        match (result.detections.first(), result.presence) {
            (None, _) => println!("{}: no face ({}×{})", path.display(), image.width, image.height),
            (Some(d), presence) => println!(
                "{}: no face (best detection score {:.3}, landmarker presence {:.3} ≤ 0.5)",
                path.display(),
                d.score,
                presence.unwrap_or(0.0)
            ),
        }
        return;
    };
    let (min, max) = face.landmarks.bounds();
    match &face.detection {
        Some(d) => println!(
            "{}: face, score {:.3}, box ({:.1}, {:.1})–({:.1}, {:.1}) px, presence {:.3}, landmarks span ({:.1}, {:.1})–({:.1}, {:.1})",
            path.display(),
            d.score,
            d.box_min.x,
            d.box_min.y,
            d.box_max.x,
            d.box_max.y,
            face.landmarks.presence,
            min.x,
            min.y,
            max.x,
            max.y
        ),
        None => println!("{}: face (tracked), presence {:.3}", path.display(), face.landmarks.presence),
    }
    println!("  landmarks (x, y, z px):");
    for (row, chunk) in face.landmarks.points.chunks(6).enumerate() {
        let cells: Vec<String> = chunk.iter().map(|p| format!("({:7.1},{:7.1},{:6.1})", p.x, p.y, p.z)).collect();
        println!("  {:>3}: {}", row * 6, cells.join(" "));
    }
    println!("  blendshapes:");
    let named: Vec<(&str, f32)> = face.blendshapes.named().collect();
    for chunk in named.chunks(4) {
        let cells: Vec<String> = chunk.iter().map(|(n, s)| format!("{n:>20} {s:.3}")).collect();
        println!("  {}", cells.join("  "));
    }
}

fn overlay_path(dir: &Path, image: &Path) -> PathBuf {
    let stem = image.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "image".into());
    dir.join(format!("{stem}.landmarks.png"))
}

fn write_overlay(path: &Path, image: &RgbImage, result: &StillResult) -> anyhow::Result<()> {
    let mut rgb = image.data.clone();
    let (w, h) = (image.width as usize, image.height as usize);
    if let Some(mut canvas) = Canvas::new(&mut rgb, w, h, w) {
        for d in &result.detections {
            draw_detection(&mut canvas, d);
        }
        if let Some(face) = &result.face {
            let radius = (image.width.max(image.height) / 400).clamp(1, 4) as i64;
            draw_landmarks(&mut canvas, &face.landmarks, radius);
        }
    }
    write_rgb_png(path, image.width, image.height, &rgb)
}

pub fn landmarks(args: &LandmarksArgs) -> anyhow::Result<()> {
    let runtime = super::open_runtime(&args.inference)?;
    let mut models = FaceModels::open(&runtime, &FaceModelFiles::default(), DetectorParams::default())?;
    if let Some(dir) = &args.overlay {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let mut failed = 0usize;
    for path in &args.images {
        // One unreadable image must not hide the results of the others; it is reported and counted.
        let image = match read_rgb_image(path) {
            Ok(image) => image,
            Err(e) => {
                eprintln!("error: {e:#}");
                failed += 1;
                continue;
            }
        };
        let result = find_face(&mut models, &image).with_context(|| format!("{}", path.display()))?;
        if args.json {
            println!("{}", serde_json::to_string(&to_json(path, &image, &result))?);
        } else {
            print_text(path, &image, &result);
        }
        if let Some(dir) = &args.overlay {
            let out = overlay_path(dir, path);
            write_overlay(&out, &image, &result)?;
            if !args.json {
                println!("  overlay: {}", out.display());
            }
        }
    }
    anyhow::ensure!(failed == 0, "{failed} of {} images could not be read", args.images.len());
    Ok(())
}
