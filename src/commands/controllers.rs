//! `vfad controllers`: the face landmarker on an avatar's source render, landmarks bound to vertices, a
//! controller file for `vfad bake --controllers`, and a report of what was kept and why the rest was not.

use glam::Vec2;

use super::bake::open_avatar;
use crate::avatar::landmark_controllers::{controllers_from_landmarks, LandmarkControllerParams, LandmarkRejection};
use crate::avatar::view::SourceView;
use crate::cli::ControllersArgs;
use crate::face::{DetectorParams, FaceModelFiles, FaceModels};
use crate::viz::{write_rgb_png, Canvas};

const KEPT: [u8; 3] = [0, 230, 0];
const REJECTED: [u8; 3] = [230, 0, 0];

pub fn controllers(args: &ControllersArgs) -> anyhow::Result<()> {
    let avatar = open_avatar(&args.avatar, true)?;
    let view = SourceView::new(&avatar, args.size)?;
    let runtime = super::open_runtime(&args.inference)?;
    let mut models = FaceModels::open(&runtime, &FaceModelFiles::default(), DetectorParams::default())?;
    let (set, report) = controllers_from_landmarks(&mut models, &avatar, &view, &LandmarkControllerParams::default())?;
    if let Some(path) = &args.overlay {
        let mut rgb: Vec<u8> = view.render.color.iter().flatten().copied().collect();
        let (w, h) = (view.render.width as usize, view.render.height as usize);
        if let Some(mut canvas) = Canvas::new(&mut rgb, w, h, w) {
            let radius = (args.size / 256).max(1) as i64;
            for r in &report.rejected {
                canvas.dot(Vec2::from(r.pixel), radius - 1, REJECTED);
            }
            for c in &set.controllers {
                if let Some(p) = view.camera.project(avatar.source.positions[c.vertex as usize]) {
                    canvas.dot(p.pixel, radius, KEPT);
                }
            }
        }
        write_rgb_png(path, w as u32, h as u32, &rgb)?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else if !report.face_found {
        println!(
            "{}: no face found on the {}² render (landmarker presence {:.3}); no controllers",
            args.avatar.display(),
            args.size,
            report.presence
        );
    } else {
        println!(
            "{}: face found (region from {}, presence {:.3}); {} of {} landmarks kept; rejected: {} off the avatar, {} at a depth jump, {} too close to another, {} on an already used vertex",
            args.avatar.display(),
            report.region_from,
            report.presence,
            report.kept,
            report.landmarks,
            report.count(|r| matches!(r, LandmarkRejection::OffAvatar)),
            report.count(|r| matches!(r, LandmarkRejection::DepthJump)),
            report.count(|r| matches!(r, LandmarkRejection::TooClose { .. })),
            report.count(|r| matches!(r, LandmarkRejection::SameVertex { .. })),
        );
    }
    anyhow::ensure!(report.face_found, "{}: the face landmarker found no face on the avatar's render", args.avatar.display());
    set.save(&args.out)?;
    if !args.json {
        println!("wrote {} controllers to {}", set.controllers.len(), args.out.display());
    }
    Ok(())
}
