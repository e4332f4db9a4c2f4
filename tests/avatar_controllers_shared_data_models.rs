//! Controllers found by the face landmarker on avatar renders. The MediaPipe canonical face is the
//! independent check: its vertex i *is* landmark i, so a landmark bound to vertex v is off by |P[v] − P[i]|.

mod common;

use vfa_geometry::io::{load_avatar, LoadOptions};
use vfad::avatar::landmark_controllers::{controllers_from_landmarks, LandmarkControllerParams};
use vfad::avatar::view::SourceView;
use vfad::face::landmarks::LIPS_OUTER;
use vfad::face::{DetectorParams, FaceModelFiles, FaceModels};
use vfad::inference::{Runtime, RuntimeConfig};

fn models() -> Option<FaceModels> {
    let models_dir = common::models_dir()?;
    let runtime = Runtime::new(RuntimeConfig { models_dir, ..RuntimeConfig::default() }).unwrap();
    Some(FaceModels::open(&runtime, &FaceModelFiles::default(), DetectorParams::default()).unwrap())
}

#[test]
fn shared_data_canonical_face_landmarks_bind_to_their_own_vertices_models() {
    let (Some(path), Some(mut models)) = (common::shared_data("avatars/mediapipe-canonical-face/canonical_face_model.obj"), models()) else {
        return;
    };
    let avatar = load_avatar(&path, &LoadOptions::default()).unwrap();
    let positions = &avatar.source.positions;
    let (lo, hi) = positions.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), p| (lo.min(p.y), hi.max(p.y)));
    let face_height = hi - lo;
    for size in [256, 512] {
        let view = SourceView::new(&avatar, size).unwrap();
        let (set, report) = controllers_from_landmarks(&mut models, &avatar, &view, &LandmarkControllerParams::default()).unwrap();
        assert!(report.face_found && report.presence > 0.9, "{size}: {report:?}");
        assert_eq!(report.landmarks, 478);
        assert_eq!(report.kept + report.rejected.len(), 478, "every landmark is kept or has a reason");
        assert!(set.controllers.len() >= 120, "{size}: only {} controllers", set.controllers.len());
        set.validate(positions.len(), "detected").unwrap();
        // The outer lip (20 landmarks) is kept whole, except where two lip landmarks share a vertex.
        let lips_kept = LIPS_OUTER.iter().filter(|&&l| set.controllers.iter().any(|c| c.landmark == l as u32)).count();
        assert!(lips_kept >= 18, "{size}: {lips_kept} of 20 lip landmarks kept");

        let mut errors: Vec<f32> = set
            .controllers
            .iter()
            .filter(|c| (c.landmark as usize) < positions.len()) // iris landmarks have no vertex of their own
            .map(|c| (positions[c.vertex as usize] - positions[c.landmark as usize]).length() / face_height)
            .collect();
        errors.sort_by(f32::total_cmp);
        let median = errors[errors.len() / 2];
        let p90 = errors[errors.len() * 9 / 10];
        eprintln!("{size}²: {} controllers, landmark→vertex error median {:.2} %, p90 {:.2} % of face height", errors.len(), 100.0 * median, 100.0 * p90);
        assert!(median < 0.03 && p90 < 0.06, "{size}: median {median}, p90 {p90}");
    }
}

#[test]
fn shared_data_non_human_avatar_reports_no_face_models() {
    let (Some(path), Some(mut models)) = (common::shared_data("avatars/suzanne/glTF/Suzanne.gltf"), models()) else {
        return;
    };
    let avatar = load_avatar(&path, &LoadOptions::default()).unwrap();
    let view = SourceView::new(&avatar, 256).unwrap();
    let (set, report) = controllers_from_landmarks(&mut models, &avatar, &view, &LandmarkControllerParams::default()).unwrap();
    // A monkey head is not a human face to MediaPipe: no controllers, said plainly (a controller file or
    // `vfad bake --emit-controllers` serves such avatars).
    assert!(!report.face_found && set.controllers.is_empty() && report.kept == 0, "{report:?}");
    let out_dir = tempfile::tempdir().unwrap();
    let out = out_dir.path().join("c.json");
    let run = common::vfad(&["controllers", "--avatar", path.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(run.status.code(), Some(1));
    assert!(common::stderr(&run).contains("found no face on the avatar's render"), "{}", common::stderr(&run));
    assert!(!out.exists(), "no controller file is written for a failed detection");
}
