//! `vfad snapshot`: the avatar's source render for a person to look at — colour (left) and depth (right)
//! side by side, controllers as dots on the colour half (green: used, red: hidden, so a rig would drop it).

use anyhow::Context;
use glam::Vec2;
use vfa_geometry::render::BACKGROUND;

use crate::avatar::bake::place_controllers;
use crate::avatar::controllers::ControllerSet;
use crate::avatar::view::SourceView;
use crate::cli::SnapshotArgs;
use crate::commands::bake::{open_avatar, resolve_controllers};
use crate::viz::{write_rgb_png, Canvas};

const USED: [u8; 3] = [40, 230, 60];
const HIDDEN: [u8; 3] = [240, 40, 40];

pub fn snapshot(args: &SnapshotArgs) -> anyhow::Result<()> {
    if !(16..=4096).contains(&args.size) {
        anyhow::bail!("--size {} is invalid (expected 16..=4096)", args.size);
    }
    let avatar = open_avatar(&args.avatar, true)?;
    let controllers = match (&args.controllers, ControllerSet::is_canonical_face(avatar.source.vertex_count(), avatar.source.triangles.len())) {
        (None, false) => {
            println!("no controller file and not the canonical face: drawing no controllers");
            None
        }
        (path, _) => Some(resolve_controllers(path.as_deref(), &avatar)?),
    };
    let view = SourceView::new(&avatar, args.size).with_context(|| format!("cannot render {}", args.avatar.display()))?;
    let (w, h) = (view.render.width as usize, view.render.height as usize);
    let mut image = vec![0u8; 2 * w * h * 3];
    let (lo, hi) = (view.depth_range.near, view.depth_range.far);
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let left = (y * 2 * w + x) * 3;
            image[left..left + 3].copy_from_slice(&view.render.color[i]);
            if view.render.triangle[i] != BACKGROUND {
                // Near = bright, far = dark, over the rig's padded depth range.
                let t = ((view.render.depth[i] - lo) / (hi - lo)).clamp(0.0, 1.0);
                let g = (255.0 * (1.0 - 0.85 * t)).round() as u8;
                let right = left + w * 3;
                image[right..right + 3].copy_from_slice(&[g, g, g]);
            }
        }
    }
    let radius = (args.size / 256).max(1) as i64;
    // Controllers are drawn on the colour half, the left w columns of the 2w-wide picture.
    let mut canvas = Canvas::new(&mut image, w, h, 2 * w).context("snapshot buffer has the wrong size")?;
    let (mut used, mut hidden) = (0, 0);
    if let Some(set) = &controllers {
        let (placed, rejected) = place_controllers(&avatar, set, &view);
        for c in &placed {
            canvas.dot(Vec2::from(c.source_pixel), radius, USED);
        }
        for r in &rejected {
            let position = avatar.source.positions.get(r.vertex as usize).copied();
            if let Some(p) = position.and_then(|p| view.camera.project(p)) {
                canvas.dot(p.pixel, radius, HIDDEN);
            }
        }
        used = placed.len();
        hidden = rejected.len();
    }
    write_rgb_png(&args.out, 2 * w as u32, h as u32, &image)?;
    println!(
        "wrote {} ({}x{}: colour | depth), {} foreground pixels, controllers: {used} visible, {hidden} hidden",
        args.out.display(),
        2 * w,
        h,
        view.render.foreground_pixels()
    );
    Ok(())
}
