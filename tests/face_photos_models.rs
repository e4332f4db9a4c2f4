//! The face front-end on real photographs (scikit-image's public-domain/CC0 test images, installed by
//! scripts/setup-test-images) with the real models (scripts/setup-models).
//!
//! Reference points on the astronaut were read by eye from a 4× zoom of the untouched photograph (pupil centres,
//! mouth corners, nose tip), so they are independent of the models; ±2 px is the reading accuracy.

mod common;

use glam::Vec2;
use vfad::color::RgbImage;
use vfad::commands::landmarks::read_rgb_image;
use vfad::face::landmarks::{LEFT_IRIS_CENTER, LEFT_MOUTH_CORNER, NOSE_TIP, RIGHT_IRIS_CENTER, RIGHT_MOUTH_CORNER};
use vfad::face::{
    find_face, sample_rect, Border, DetectorParams, FaceModelFiles, FaceModels, FaceTracker, RotatedRect,
};
use vfad::inference::{Runtime, RuntimeConfig};

fn runtime() -> Option<Runtime> {
    let models_dir = common::models_dir()?;
    Some(Runtime::new(RuntimeConfig { models_dir, ..RuntimeConfig::default() }).expect("runtime loads"))
}

fn models(runtime: &Runtime) -> FaceModels {
    FaceModels::open(runtime, &FaceModelFiles::default(), DetectorParams::default()).expect("models open")
}

fn photo(name: &str) -> Option<RgbImage> {
    Some(read_rgb_image(&common::test_image(name)?).expect("photo decodes"))
}

/// Hand-read positions on astronaut.png (512×512).
const ASTRONAUT_TRUTH: [(usize, &str, Vec2); 5] = [
    (RIGHT_IRIS_CENTER, "right pupil", Vec2::new(203.75, 100.5)),
    (LEFT_IRIS_CENTER, "left pupil", Vec2::new(246.25, 103.75)),
    (RIGHT_MOUTH_CORNER, "right mouth corner", Vec2::new(203.75, 141.25)),
    (LEFT_MOUTH_CORNER, "left mouth corner", Vec2::new(244.25, 140.5)),
    (NOSE_TIP, "nose tip", Vec2::new(223.75, 125.5)),
];

/// Resamples `image` through `rect` into a `width × height` image (a rotation, a shift, a scale or a mirror
/// of the photograph, with black outside).
fn warp(image: &RgbImage, rect: &RotatedRect, size: usize) -> RgbImage {
    let mut values = Vec::new();
    sample_rect(image, rect, size, (0.0, 255.0), Border::Black, &mut values);
    RgbImage { width: size as u32, height: size as u32, data: values.iter().map(|v| v.round() as u8).collect() }
}

fn mirror(image: &RgbImage) -> RgbImage {
    let (w, h) = (image.width as usize, image.height as usize);
    let mut data = vec![0u8; w * h * 3];
    for y in 0..h {
        for x in 0..w {
            let (src, dst) = ((y * w + x) * 3, (y * w + (w - 1 - x)) * 3);
            data[dst..dst + 3].copy_from_slice(&image.data[src..src + 3]);
        }
    }
    RgbImage { width: image.width, height: image.height, data }
}

#[test]
fn astronaut_face_box_landmarks_and_expression_models() {
    let (Some(runtime), Some(image)) = (runtime(), photo("astronaut.png")) else { return };
    let mut models = models(&runtime);
    let result = find_face(&mut models, &image).unwrap();
    assert_eq!(result.detections.len(), 1, "{:?}", result.detections);
    let detection = &result.detections[0];
    assert!(detection.score > 0.85, "score {}", detection.score);
    // The face (hairline to chin, ear to ear) spans roughly x 180..272, y 75..180 in the photograph.
    let centre = detection.center();
    assert!((centre - Vec2::new(226.0, 128.0)).length() < 6.0, "box centre {centre}");
    assert!((80.0..110.0).contains(&detection.size().x), "box size {}", detection.size());

    let face = result.face.expect("landmarks on the astronaut");
    assert!(face.landmarks.presence > 0.9, "presence {}", face.landmarks.presence);
    assert_eq!(face.landmarks.points.len(), 478);
    let mut total = 0.0;
    for (index, what, truth) in ASTRONAUT_TRUTH {
        let got = face.landmarks.point_2d(index).unwrap();
        let error = (got - truth).length();
        total += error;
        assert!(error < 4.0, "{what} (landmark {index}) at {got}, expected {truth} (error {error:.1} px)");
    }
    eprintln!("astronaut: mean error over {} hand-read points {:.2} px", ASTRONAUT_TRUTH.len(), total / 5.0);
    // Every landmark lies on the face, none wanders to the suit or the flag.
    let (min, max) = face.landmarks.bounds();
    assert!(min.x > 170.0 && min.y > 60.0 && max.x < 285.0 && max.y < 190.0, "landmarks span {min}..{max}");

    // She smiles broadly with open eyes and a closed jaw.
    let score = |name: &str| face.blendshapes.get(name).unwrap();
    assert!(score("mouthSmileLeft") > 0.5 && score("mouthSmileRight") > 0.5, "smile {:?}", face.blendshapes);
    assert!(score("eyeBlinkLeft") < 0.3 && score("eyeBlinkRight") < 0.3);
    assert!(score("jawOpen") < 0.3);
}

#[test]
fn mirrored_astronaut_swaps_sides_models() {
    let (Some(runtime), Some(image)) = (runtime(), photo("astronaut.png")) else { return };
    let mut models = models(&runtime);
    let original = find_face(&mut models, &image).unwrap().face.unwrap();
    let flipped = find_face(&mut models, &mirror(&image)).unwrap().face.unwrap();
    // In the mirror image the subject's right eye is the original's left eye, reflected: x → 512 − x.
    let reflect = |p: Vec2| Vec2::new(512.0 - p.x, p.y);
    for (a, b) in [(RIGHT_IRIS_CENTER, LEFT_IRIS_CENTER), (RIGHT_MOUTH_CORNER, LEFT_MOUTH_CORNER)] {
        let expected = reflect(original.landmarks.point_2d(b).unwrap());
        let got = flipped.landmarks.point_2d(a).unwrap();
        assert!((got - expected).length() < 3.0, "landmark {a}: {got} vs mirrored {expected}");
    }
    // The subject's right iris stays on the image's left in both.
    assert!(flipped.landmarks.point_2d(RIGHT_IRIS_CENTER).unwrap().x < flipped.landmarks.point_2d(LEFT_IRIS_CENTER).unwrap().x);
}

#[test]
fn face_in_a_wide_frame_maps_back_through_the_letterbox_models() {
    let (Some(runtime), Some(image)) = (runtime(), photo("astronaut.png")) else { return };
    let mut models = models(&runtime);
    let original = find_face(&mut models, &image).unwrap().face.unwrap();
    // The photograph pasted at (700, 150) into a grey 1280×720 frame, as a 720p camera would frame a person.
    let (w, h, ox, oy) = (1280usize, 720usize, 700usize, 150usize);
    let mut data = vec![90u8; w * h * 3];
    for y in 0..512 {
        let src = y * 512 * 3;
        let dst = ((y + oy) * w + ox) * 3;
        data[dst..dst + 512 * 3].copy_from_slice(&image.data[src..src + 512 * 3]);
    }
    let wide = RgbImage { width: w as u32, height: h as u32, data };
    let face = find_face(&mut models, &wide).unwrap().face.expect("face in the 720p frame");
    let offset = Vec2::new(ox as f32, oy as f32);
    for (index, what, _) in ASTRONAUT_TRUTH {
        let expected = original.landmarks.point_2d(index).unwrap() + offset;
        let got = face.landmarks.point_2d(index).unwrap();
        // The detector sees the face 2.5× smaller here, so its region differs; landmarks must still agree.
        assert!((got - expected).length() < 3.0, "{what}: {got} vs {expected}");
    }
}

#[test]
fn tracker_follows_a_rolling_head_models() {
    let (Some(runtime), Some(image)) = (runtime(), photo("astronaut.png")) else { return };
    let mut tracker = FaceTracker::new(models(&runtime));
    // The head rolls up to 40° in 5° steps: the photograph rotated about the face centre (which the views put
    // at the frame centre). The tracked region must turn with it, so every landmark stays where the rotation
    // puts it.
    let pivot = Vec2::new(226.0, 128.0);
    let upright = RotatedRect { center: pivot, width: 512.0, height: 512.0, rotation: 0.0 };
    let first = tracker.observe(&warp(&image, &upright, 512)).unwrap().expect("face in frame 0");
    assert!(first.detection.is_some(), "frame 0 runs the detector");
    let mut frames_tracked = 0;
    for step in 1..=8 {
        let angle = (5.0 * step as f32).to_radians();
        // Sampling through a rect turned by −angle shows the photograph turned by +angle.
        let view = RotatedRect { center: pivot, width: 512.0, height: 512.0, rotation: -angle };
        let frame = warp(&image, &view, 512);
        let seen = tracker.observe(&frame).unwrap().unwrap_or_else(|| panic!("face lost at {}°", 5 * step));
        frames_tracked += usize::from(seen.detection.is_none());
        for (index, what, _) in ASTRONAUT_TRUTH {
            // Frame-0 landmark back in photograph pixels, then where this frame shows that point.
            let in_photo = upright.to_image(first.landmarks.point_2d(index).unwrap() / 512.0);
            let expected = view.to_unit(in_photo) * 512.0;
            let got = seen.landmarks.point_2d(index).unwrap();
            assert!((got - expected).length() < 4.0, "{}°: {what} at {got}, expected {expected}", 5 * step);
        }
    }
    assert_eq!(frames_tracked, 8, "every later frame is tracked from the previous landmarks, without the detector");
}

#[test]
fn images_without_a_face_report_none_models() {
    let Some(runtime) = runtime() else { return };
    let mut models = models(&runtime);
    for name in ["chelsea.png", "coffee.png"] {
        let Some(image) = photo(name) else { return };
        let result = find_face(&mut models, &image).unwrap();
        assert!(result.face.is_none(), "{name}: {:?}", result.detections);
    }
    // A uniform grey frame and a black one: nothing, and no NaN surprises.
    for value in [0u8, 128] {
        let flat = RgbImage { width: 640, height: 480, data: vec![value; 640 * 480 * 3] };
        let result = find_face(&mut models, &flat).unwrap();
        assert!(result.detections.is_empty() && result.face.is_none());
    }
}

#[test]
fn half_profile_cameraman_is_detected_on_his_head_models() {
    let (Some(runtime), Some(image)) = (runtime(), photo("camera.png")) else { return };
    let mut models = models(&runtime);
    let result = find_face(&mut models, &image).unwrap();
    // His head (hair to chin) is around x 165..265, y 65..205; the camera hides one eye, so only the detection
    // is asserted, not the landmarker's verdict on the half-hidden face.
    let best = result.detections.first().expect("a detection on the cameraman");
    let c = best.center();
    assert!((165.0..265.0).contains(&c.x) && (100.0..205.0).contains(&c.y), "detection at {c}");
}

