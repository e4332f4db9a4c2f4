//! `vfad bake` and `vfad snapshot` on the real avatars in ../shared/data: the canonical face (identity
//! controllers), the iris variant (3 components) and Suzanne (the shipped controller file).

mod common;

use std::path::{Path, PathBuf};

use common::{shared_data, stderr, stdout, vfad};

const CANONICAL: &str = "avatars/mediapipe-canonical-face/canonical_face_model.obj";
const IRIS: &str = "avatars/mediapipe-canonical-face/face_model_with_iris.obj";
const SUZANNE: &str = "avatars/suzanne/glTF/Suzanne.gltf";
const SUZANNE_CONTROLLERS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/avatars/suzanne.controllers.json");

fn renders_dir() -> PathBuf {
    let dir = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/target/renders"));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Bakes (twice: the second must hit the cache) and checks the rig file; returns the rig JSON.
fn bake(avatar: &Path, controllers: Option<&str>, vertices: u64, components: usize) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rig.json");
    let cache = dir.path().join("cache");
    let mut args = vec!["bake", "--avatar", avatar.to_str().unwrap(), "--out", out.to_str().unwrap(), "--cache-dir", cache.to_str().unwrap()];
    if let Some(c) = controllers {
        args.extend(["--controllers", c]);
    }
    let run = vfad(&args);
    assert!(run.status.success(), "{}", stderr(&run));
    let text = stdout(&run);
    assert!(text.contains(&format!("{vertices} source vertices")), "{text}");
    assert!(text.contains(&format!("{components} component(s)")), "{text}");
    assert!(text.contains("cache        miss"), "{text}");
    let again = vfad(&args);
    assert!(again.status.success(), "{}", stderr(&again));
    assert!(stdout(&again).contains("cache        hit"), "{}", stdout(&again));

    let rig: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(rig["vertex_count"].as_u64(), Some(vertices));
    let k = rig["weights"]["k"].as_u64().unwrap() as usize;
    assert_eq!(k, 10);
    let w: Vec<f64> = rig["weights"]["weight"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    for (v, chunk) in w.chunks(k).enumerate() {
        let sum: f64 = chunk.iter().sum();
        assert!((sum - 1.0).abs() < 1e-4, "vertex {v} weights sum to {sum}");
    }
    let near = rig["depth_range"]["near"].as_f64().unwrap();
    let far = rig["depth_range"]["far"].as_f64().unwrap();
    assert!(near > 0.0 && far > near);
    for c in rig["controllers"].as_array().unwrap() {
        let px = c["source_pixel"].as_array().unwrap();
        for p in px {
            let p = p.as_f64().unwrap();
            assert!((0.0..256.0).contains(&p), "controller pixel {px:?} inside the 256² source render");
        }
    }
    rig
}

fn snapshot(avatar: &Path, controllers: Option<&str>, name: &str) {
    let out = renders_dir().join(name);
    let mut args = vec!["snapshot", "--avatar", avatar.to_str().unwrap(), "--out", out.to_str().unwrap()];
    if let Some(c) = controllers {
        args.extend(["--controllers", c]);
    }
    let run = vfad(&args);
    assert!(run.status.success(), "{}", stderr(&run));
    let img = image::open(&out).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (1024, 512));
    // Colour half: something rendered at the centre, background in the corner; green controller dots.
    assert_ne!(img.get_pixel(256, 256).0, [0, 0, 0]);
    assert_eq!(img.get_pixel(2, 2).0, [0, 0, 0]);
    let green = img.enumerate_pixels().filter(|(x, _, p)| *x < 512 && p.0 == [40, 230, 60]).count();
    assert!(green > 100, "controller dots drawn ({green} pixels)");
    // Depth half: foreground where the colour half has it.
    assert_ne!(img.get_pixel(512 + 256, 256).0, [0, 0, 0]);
}

#[test]
fn bake_and_snapshot_canonical_face_shared_data() {
    let Some(mesh) = shared_data(CANONICAL) else { return };
    let rig = bake(&mesh, None, 468, 1);
    assert_eq!(rig["controllers"].as_array().unwrap().len(), 468, "identity map, all visible");
    assert_eq!(rig["fallback_vertices"].as_array().unwrap().len(), 0);
    snapshot(&mesh, None, "snapshot_canonical_face.png");
}

#[test]
fn bake_and_snapshot_iris_mesh_with_three_components_shared_data() {
    let Some(mesh) = shared_data(IRIS) else { return };
    let rig = bake(&mesh, None, 478, 3);
    let controllers = rig["controllers"].as_array().unwrap();
    // The iris points 468..477 are landmarks too, so every component has controllers and none falls back.
    assert!(controllers.iter().any(|c| c["landmark"] == 473));
    assert_eq!(rig["fallback_vertices"].as_array().unwrap().len(), 0);
    snapshot(&mesh, None, "snapshot_face_with_iris.png");
}

#[test]
fn bake_and_snapshot_suzanne_with_shipped_controllers_shared_data() {
    let Some(mesh) = shared_data(SUZANNE) else { return };
    let rig = bake(&mesh, Some(SUZANNE_CONTROLLERS), 2012, 3);
    let n = rig["controllers"].as_array().unwrap().len();
    assert!((400..=468).contains(&n), "{n} of the 468 controllers used");
    snapshot(&mesh, Some(SUZANNE_CONTROLLERS), "snapshot_suzanne.png");
}

#[test]
fn suzanne_controller_file_is_reproducible_shared_data() {
    let Some(mesh) = shared_data(SUZANNE) else { return };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s.json");
    let run = vfad(&["bake", "--avatar", mesh.to_str().unwrap(), "--emit-controllers", "468", "--out", out.to_str().unwrap()]);
    assert!(run.status.success(), "{}", stderr(&run));
    assert_eq!(std::fs::read_to_string(&out).unwrap(), std::fs::read_to_string(SUZANNE_CONTROLLERS).unwrap());
}

#[test]
fn bake_without_controllers_needs_a_file_on_suzanne_shared_data() {
    let Some(mesh) = shared_data(SUZANNE) else { return };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rig.json");
    let run = vfad(&["bake", "--avatar", mesh.to_str().unwrap(), "--out", out.to_str().unwrap(), "--no-cache"]);
    assert!(!run.status.success());
    assert!(stderr(&run).contains("--controllers"), "{}", stderr(&run));
    assert!(!out.exists());
}

#[test]
fn bake_inverse_square_rig_differs_and_is_cached_apart_shared_data() {
    let Some(mesh) = shared_data(SUZANNE) else { return };
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let bake = |interpolation: &[&str], out: &str| {
        let out = dir.path().join(out);
        let mut args = vec!["bake", "--avatar", mesh.to_str().unwrap(), "--controllers", SUZANNE_CONTROLLERS, "--out", out.to_str().unwrap()];
        args.extend(["--cache-dir", cache.to_str().unwrap()]);
        args.extend(interpolation);
        let run = vfad(&args);
        (run, out)
    };
    // The default is linear MLS; the paper's inverse-square weights are the option.
    let (run, mls) = bake(&[], "mls.json");
    assert!(run.status.success(), "{}", stderr(&run));
    assert!(stdout(&run).contains("linear-mls interpolation"), "{}", stdout(&run));
    let (run, plain) = bake(&["--interpolation", "inverse-square"], "plain.json");
    assert!(run.status.success(), "{}", stderr(&run));
    // A different rig, not the MLS one from the cache.
    assert!(stdout(&run).contains("cache        miss") && stdout(&run).contains("inverse-square interpolation"), "{}", stdout(&run));
    let read = |p: &Path| -> serde_json::Value { serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap() };
    let (plain, mls) = (read(&plain), read(&mls));
    assert_eq!(plain["weights"]["controller"], mls["weights"]["controller"], "same controllers per vertex");
    assert_eq!(mls["params"]["interpolation"]["kind"], "linear_mls");
    let negative = mls["weights"]["weight"].as_array().unwrap().iter().filter(|w| w.as_f64().unwrap() < 0.0).count();
    assert!(negative > 0, "MLS coefficients include negative ones");
    assert_eq!(plain["params"]["interpolation"]["kind"], "inverse_square");
    assert!(plain["weights"]["weight"].as_array().unwrap().iter().all(|w| w.as_f64().unwrap() >= 0.0));
    // --mls-ridge belongs to linear-mls only.
    let (run, out) = bake(&["--interpolation", "inverse-square", "--mls-ridge", "0.1"], "bad.json");
    assert!(!run.status.success() && stderr(&run).contains("--mls-ridge"), "{}", stderr(&run));
    assert!(!out.exists());
}
