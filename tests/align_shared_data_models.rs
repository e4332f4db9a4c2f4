//! Alignment on the real Azure Kinect calibration (1280×720 colour, NFOV-unbinned depth from
//! ../shared/data) with a real face: the astronaut photograph pasted into the colour frame, and a depth frame
//! built through the calibration so that, once registered, a face-shaped blob at 650 mm sits on her face in
//! front of a wall at 1500 mm. The expected aligned planes follow from that construction.

mod common;

use glam::Vec2;
use vfa_backend::calibration::CameraId;
use vfa_backend::Calibration;
use vfad::color::RgbImage;
use vfad::commands::landmarks::read_rgb_image;
use vfad::face::landmarks::RIGHT_IRIS_CENTER;
use vfad::face::{AlignParams, Aligner, DetectorParams, FaceModelFiles, FaceModels, FaceTracker};
use vfad::frames::AlignedFrame;
use vfad::inference::{Runtime, RuntimeConfig};
use vfad::viz::write_rgb_png;

const FACE_MM: u16 = 650;
const WALL_MM: u16 = 1500;
/// The astronaut's face in her photograph: centre and half-axes of an ellipse inside the face outline.
const FACE_CENTRE: Vec2 = Vec2::new(226.0, 128.0);
const FACE_RADII: Vec2 = Vec2::new(38.0, 48.0);
const PUPIL: Vec2 = Vec2::new(203.75, 100.5);

fn calibration() -> Option<Calibration> {
    let path = common::shared_data(common::K4A_RECORDING)?;
    let reader = vfa_replay::open_recording(&path).unwrap();
    Some(reader.calibration().clone())
}

fn in_face(p: Vec2, offset: Vec2, shrink: f32) -> f32 {
    let d = (p - offset - FACE_CENTRE) / (FACE_RADII - Vec2::splat(shrink));
    d.length_squared()
}

/// The colour frame: mid-grey with the photograph at `offset`.
fn color_frame(photo: &RgbImage, offset: Vec2) -> RgbImage {
    let (w, h) = (1280usize, 720usize);
    let mut data = vec![128u8; w * h * 3];
    let (ox, oy) = (offset.x as usize, offset.y as usize);
    for y in 0..photo.height as usize {
        let src = y * photo.width as usize * 3;
        let dst = ((y + oy) * w + ox) * 3;
        data[dst..dst + photo.width as usize * 3].copy_from_slice(&photo.data[src..src + photo.width as usize * 3]);
    }
    RgbImage { width: w as u32, height: h as u32, data }
}

/// Depth pixels whose 650 mm point lands inside the face ellipse (in colour) get 650 mm; the rest the wall.
fn depth_frame(calibration: &Calibration, offset: Vec2) -> Vec<u16> {
    let depth = calibration.camera(CameraId::Depth).unwrap();
    let color = calibration.camera(CameraId::Color).unwrap();
    let to_color = calibration.extrinsics(CameraId::Depth, CameraId::Color);
    let (w, h) = (depth.intrinsics.width, depth.intrinsics.height);
    let mut out = vec![WALL_MM; (w * h) as usize];
    for v in 0..h {
        for u in 0..w {
            let Some(p) = depth.intrinsics.unproject([u as f32, v as f32], f32::from(FACE_MM)) else { continue };
            let Some(c) = color.intrinsics.project(to_color.apply(p)) else { continue };
            // OpenCV pixel centres → continuous coordinates (centre of pixel i at i + 0.5).
            if in_face(Vec2::new(c[0] + 0.5, c[1] + 0.5), offset, 0.0) <= 1.0 {
                out[(v * w + u) as usize] = FACE_MM;
            }
        }
    }
    out
}

fn save(frame: &AlignedFrame, name: &str) {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("align");
    std::fs::create_dir_all(&dir).unwrap();
    write_rgb_png(&dir.join(format!("{name}_color.png")), frame.size, frame.size, &frame.color_rgb8()).unwrap();
    let depth = vfad::commands::export_aligned::depth_plane_rgb8(frame);
    write_rgb_png(&dir.join(format!("{name}_depth.png")), frame.size, frame.size, &depth).unwrap();
}

#[test]
fn shared_data_aligned_face_crop_is_stable_and_background_free_models() {
    let (Some(calibration), Some(models_dir), Some(photo_path)) =
        (calibration(), common::models_dir(), common::test_image("astronaut.png"))
    else {
        return;
    };
    let photo = read_rgb_image(&photo_path).unwrap();
    let runtime = Runtime::new(RuntimeConfig { models_dir, ..RuntimeConfig::default() }).unwrap();
    let models = FaceModels::open(&runtime, &FaceModelFiles::default(), DetectorParams::default()).unwrap();
    let mut aligner = Aligner::new(&calibration, FaceTracker::new(models), AlignParams::default());

    let offset = Vec2::new(384.0, 104.0);
    let color = color_frame(&photo, offset);
    let depth = depth_frame(&calibration, offset);
    let first = aligner.align(0, 0, &color, Some(&depth)).unwrap();
    save(&first, "frame0");
    assert!(first.quality.face_found && first.quality.depth_present && first.quality.locked_here, "{:?}", first.quality);
    let crop = first.crop.unwrap();
    let norm = first.depth.unwrap();
    // The blob is 650 mm from the depth camera; the colour camera is tilted ~6° to it and offset, so in its
    // frame (where registered depth lives) the face is 650–690 mm away. The window is ±150 mm around the median.
    let centre = (norm.near_mm + norm.far_mm) / 2.0;
    assert!((640.0..700.0).contains(&centre) && (norm.far_mm - norm.near_mm - 300.0).abs() < 1e-3, "{norm:?}");
    let registered = vfa_backend::calibration::DepthToColor::new(&calibration).unwrap().register(&depth).unwrap();
    assert_eq!(first.size, 256);
    assert_eq!(first.rgbd.len(), 4 * 256 * 256);

    let n = 256 * 256;
    let (mut face_px, mut wall_px) = (0, 0);
    for v in 0..256 {
        for u in 0..256 {
            let i = v * 256 + u;
            let image_p = crop.image_from_crop(Vec2::new(u as f32 + 0.5, v as f32 + 0.5), 256);
            // 3 px away from the blob's outline either way, where registration rounding cannot reach.
            let inside = in_face(image_p, offset, 3.0) <= 1.0;
            let outside = in_face(image_p, offset, -3.0) > 1.0;
            let planes: Vec<f32> = (0..4).map(|c| first.rgbd[c * n + i]).collect();
            if inside {
                face_px += 1;
                let z = registered[image_p.y as usize * 1280 + image_p.x as usize];
                let expected = norm.normalize(f32::from(z));
                assert!(z > 600 && z < 720, "registered face depth {z} at ({u},{v})");
                assert!((planes[3] - expected).abs() < 1e-6, "face depth at ({u},{v}) is {}, expected {expected}", planes[3]);
                assert!(planes[..3].iter().any(|&c| c > -0.99), "face colour at ({u},{v}) is background");
            } else if outside {
                wall_px += 1;
                assert_eq!(planes, vec![-1.0; 4], "wall at ({u},{v}) must be background in all planes");
            }
        }
    }
    assert!(face_px > 5000 && wall_px > 5000, "face {face_px} px, wall {wall_px} px");
    let pupil = first.landmarks.as_ref().unwrap()[RIGHT_IRIS_CENTER].truncate();
    let expected = crop.crop_from_image(PUPIL + offset, 256);
    assert!((pupil - expected).length() < 4.0 * 256.0 / crop.side + 1.0, "pupil in crop {pupil} vs {expected}");

    // The head moves 24 px right and 8 px down: the crop stays where it was locked, the face moves in it.
    let moved = Vec2::new(24.0, 8.0);
    let second = aligner
        .align(1, 33_333_333, &color_frame(&photo, offset + moved), Some(&depth_frame(&calibration, offset + moved)))
        .unwrap();
    save(&second, "frame1_moved");
    assert!(second.quality.face_found && !second.quality.locked_here);
    assert_eq!(second.crop, Some(crop), "the crop is locked, not re-centred");
    assert_eq!(second.depth, Some(norm));
    let pupil_moved = second.landmarks.as_ref().unwrap()[RIGHT_IRIS_CENTER].truncate();
    let shift = (pupil_moved - pupil) * crop.side / 256.0;
    assert!((shift - moved).length() < 3.0, "pupil moved {shift} image px, the head {moved}");

    // No face in the next frame (the performer left): the crop is kept, the frame says so.
    let empty = RgbImage { width: 1280, height: 720, data: vec![128; 1280 * 720 * 3] };
    let third = aligner.align(2, 66_666_666, &empty, Some(&vec![WALL_MM; depth.len()])).unwrap();
    assert!(!third.quality.face_found && third.landmarks.is_none() && third.blendshapes.is_none());
    assert_eq!(third.crop, Some(crop));
    assert!(third.rgbd.iter().all(|&v| v == -1.0), "wall only: all background");

    // A colour image that is not the calibration's size is an error naming both sizes.
    let small = RgbImage { width: 640, height: 480, data: vec![0; 640 * 480 * 3] };
    let err = aligner.align(3, 0, &small, None).unwrap_err().to_string();
    assert!(err.contains("640×480") && err.contains("1280×720"), "{err}");
}

#[test]
fn shared_data_real_recording_has_no_face_and_aligns_to_background_models() {
    let (Some(path), Some(models_dir)) = (common::shared_data(common::K4A_RECORDING), common::models_dir()) else {
        return;
    };
    let mut reader = vfa_replay::open_recording(&path).unwrap();
    let runtime = Runtime::new(RuntimeConfig { models_dir, ..RuntimeConfig::default() }).unwrap();
    let models = FaceModels::open(&runtime, &FaceModelFiles::default(), DetectorParams::default()).unwrap();
    let mut aligner = Aligner::new(&reader.calibration().clone(), FaceTracker::new(models), AlignParams::default());
    let decoder = vfad::color::ColorDecoder::new();
    let mut frames = 0;
    while let Some(capture) = reader.next_capture().unwrap() {
        let Some(color) = &capture.color else { continue };
        let rgb = decoder.decode(color).unwrap();
        let depth = capture.depth.as_ref().and_then(|d| d.as_u16()).map(|d| d.into_owned());
        let frame = aligner.align(frames, color.timestamp.device_ns, &rgb, depth.as_deref()).unwrap();
        assert!(!frame.quality.face_found, "a mug and a window are not a face");
        assert!(frame.crop.is_none() && frame.rgbd.iter().all(|&v| v == -1.0));
        frames += 1;
    }
    assert!(frames >= 1);
}
