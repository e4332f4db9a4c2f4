//! Rendering: crack-free closed meshes, speed at 100k triangles, point reconstruction from triangle
//! id + barycentrics, and framed renders of the real avatars written as PNGs for inspection.
#![allow(clippy::unwrap_used)] // tests may abort on unexpected failures

use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3};
use vfa_geometry::camera::{look_at, Camera, FaceFraming};
use vfa_geometry::io::{load_avatar, LoadOptions};
use vfa_geometry::render::{
    render, render_into, RenderMesh, RenderOutput, RenderSettings, BACKGROUND,
};
use vfa_geometry::{AvatarMesh, TriMesh};

use vfa_backend::testing::shared_data;

/// A closed latitude–longitude sphere: `rings`×`segments` quads, poles as fans (2·segments·(rings−1)
/// triangles), counter-clockwise from outside.
fn sphere(rings: u32, segments: u32, radius: f32) -> TriMesh {
    let mut p = vec![Vec3::new(0.0, radius, 0.0)];
    for r in 1..rings {
        let theta = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..segments {
            let phi = std::f32::consts::TAU * s as f32 / segments as f32;
            p.push(
                radius
                    * Vec3::new(
                        theta.sin() * phi.cos(),
                        theta.cos(),
                        -theta.sin() * phi.sin(),
                    ),
            );
        }
    }
    p.push(Vec3::new(0.0, -radius, 0.0));
    let bottom = p.len() as u32 - 1;
    let ring = |r: u32, s: u32| 1 + (r - 1) * segments + s % segments;
    let mut t = Vec::new();
    for s in 0..segments {
        t.push([0, ring(1, s), ring(1, s + 1)]);
        t.push([bottom, ring(rings - 1, s + 1), ring(rings - 1, s)]);
    }
    for r in 1..rings - 1 {
        for s in 0..segments {
            let (a, b, c, d) = (
                ring(r, s),
                ring(r, s + 1),
                ring(r + 1, s),
                ring(r + 1, s + 1),
            );
            t.push([a, c, d]);
            t.push([a, d, b]);
        }
    }
    TriMesh::new(p, t)
}

fn view(mesh: &TriMesh) -> RenderMesh<'_> {
    RenderMesh {
        positions: &mesh.positions,
        normals: &[],
        uvs: &[],
        colors: &[],
        triangles: &mesh.triangles,
        texture: None,
    }
}

/// Every row and column of a convex silhouette is one unbroken run of foreground pixels.
fn assert_convex_silhouette_without_holes(out: &RenderOutput) {
    let (w, h) = (out.width, out.height);
    let fg = |x: u32, y: u32| out.triangle[out.index(x, y)] != BACKGROUND;
    for y in 0..h {
        let xs: Vec<u32> = (0..w).filter(|&x| fg(x, y)).collect();
        if let (Some(&a), Some(&b)) = (xs.first(), xs.last()) {
            assert_eq!(xs.len() as u32, b - a + 1, "hole in row {y}");
        }
    }
    for x in 0..w {
        let ys: Vec<u32> = (0..h).filter(|&y| fg(x, y)).collect();
        if let (Some(&a), Some(&b)) = (ys.first(), ys.last()) {
            assert_eq!(ys.len() as u32, b - a + 1, "hole in column {x}");
        }
    }
}

#[test]
fn closed_sphere_has_no_background_pixels_inside_its_silhouette() {
    let mesh = sphere(160, 317, 1.0);
    let cam = Camera::perspective(
        0.6,
        512,
        512,
        0.1,
        100.0,
        look_at(Vec3::new(0.3, 0.2, 4.0), Vec3::ZERO, Vec3::Y),
    )
    .unwrap();
    let out = render(&view(&mesh), &cam, &RenderSettings::default()).unwrap();
    assert_convex_silhouette_without_holes(&out);
    // The silhouette of a sphere of radius 1 at distance d: a cone of half-angle asin(1/d).
    let d = Vec3::new(0.3, 0.2, 4.0).length();
    let focal = 256.0 / 0.3f32.tan();
    let r_px = focal * (1.0 / d).asin().tan();
    let expect = std::f32::consts::PI * r_px * r_px;
    let got = out.foreground_pixels() as f32;
    // The centred silhouette is a circle; the polygonal sphere is slightly inside the true one.
    assert!((got - expect).abs() < 0.01 * expect, "{got} vs {expect}");
}

#[test]
fn render_100k_triangles_512_is_allocation_free_and_hole_free() {
    // Timing lives in `cargo bench -p vfa-geometry --bench render`; this checks what must hold.
    let mesh = sphere(160, 317, 1.0);
    assert!(mesh.triangles.len() >= 100_000, "{}", mesh.triangles.len());
    let normals = mesh.vertex_normals();
    let m = RenderMesh {
        normals: &normals,
        ..view(&mesh)
    };
    let cam = Camera::perspective(
        0.6,
        512,
        512,
        0.1,
        100.0,
        look_at(Vec3::new(0.0, 0.0, 3.6), Vec3::ZERO, Vec3::Y),
    )
    .unwrap();
    let mut out = RenderOutput::new(512, 512);
    let ptr = out.depth.as_ptr();
    for _ in 0..2 {
        render_into(&m, &cam, &RenderSettings::default(), &mut out).unwrap();
    }
    assert_eq!(
        out.depth.as_ptr(),
        ptr,
        "render_into reallocated its output"
    );
    assert_convex_silhouette_without_holes(&out);
}

/// Ray–plane intersection of the pixel-centre ray with triangle `tri` (the true surface point).
fn ray_hit(cam: &Camera, pixel: Vec2, p: [Vec3; 3]) -> Vec3 {
    let eye = cam.eye();
    let dir = (cam.unproject(pixel, 1.0) - eye).normalize();
    let n = (p[1] - p[0]).cross(p[2] - p[0]);
    let t = (p[0] - eye).dot(n) / dir.dot(n);
    eye + dir * t
}

fn check_reconstruction(
    avatar: &AvatarMesh,
    cam: &Camera,
    out: &RenderOutput,
    tolerance: f32,
) -> (f32, usize) {
    let mut worst = 0.0f32;
    let mut n = 0;
    for y in 0..out.height {
        for x in 0..out.width {
            let i = out.index(x, y);
            let t = out.triangle[i];
            if t == BACKGROUND {
                continue;
            }
            let tri = avatar.render_triangles[t as usize];
            let p = tri.map(|k| avatar.render_positions[k as usize]);
            let b = out.bary[i];
            let q = p[0] * b[0] + p[1] * b[1] + p[2] * b[2];
            let pixel = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
            // Grazing triangles make the ray-plane hit ill-conditioned; compare where the view angle
            // is not extreme (|cos| > 0.2).
            let n_hat = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
            let dir = (q - cam.eye()).normalize();
            if n_hat.dot(dir).abs() > 0.2 {
                let truth = ray_hit(cam, pixel, p);
                worst = worst.max((q - truth).length());
            }
            let back = cam.unproject(pixel, out.depth[i]);
            assert!(
                (back - q).length() < 10.0 * tolerance,
                "pixel {x},{y}: {back} vs {q}"
            );
            n += 1;
        }
    }
    assert!(worst < tolerance, "worst reconstruction error {worst}");
    (worst, n)
}

fn render_dir() -> PathBuf {
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../target/renders"));
    std::fs::create_dir_all(dir).unwrap();
    dir.to_path_buf()
}

fn render_framed(avatar: &AvatarMesh, name: &str) -> (Camera, RenderOutput) {
    let cam = Camera::frame_face(
        &avatar.bounding_box(),
        Vec3::Z,
        512,
        512,
        &FaceFraming::default(),
    )
    .unwrap();
    let out = render(
        &RenderMesh::from_avatar(avatar),
        &cam,
        &RenderSettings::default(),
    )
    .unwrap();
    let tmp = tempfile::tempdir().unwrap();
    for dir in [tmp.path().to_path_buf(), render_dir()] {
        out.write_color_png(&dir.join(format!("{name}_color.png")))
            .unwrap();
        out.write_depth_png(&dir.join(format!("{name}_depth.png")))
            .unwrap();
        assert!(image::open(dir.join(format!("{name}_color.png"))).is_ok());
    }
    (cam, out)
}

/// Foreground bounding box in pixels: (min x, min y, max x, max y).
fn foreground_box(out: &RenderOutput) -> (u32, u32, u32, u32) {
    let mut b = (u32::MAX, u32::MAX, 0, 0);
    for y in 0..out.height {
        for x in 0..out.width {
            if out.triangle[out.index(x, y)] != BACKGROUND {
                b = (b.0.min(x), b.1.min(y), b.2.max(x), b.3.max(y));
            }
        }
    }
    b
}

#[test]
fn canonical_face_shared_data_renders_upright_centred_and_reconstructs() {
    let Some(path) = shared_data("avatars/mediapipe-canonical-face/canonical_face_model.obj")
    else {
        return;
    };
    let avatar = load_avatar(&path, &LoadOptions::default()).unwrap();
    let (cam, out) = render_framed(&avatar, "canonical_face");
    let (x0, y0, x1, y1) = foreground_box(&out);
    eprintln!("canonical face foreground box x {x0}..{x1}, y {y0}..{y1} of 512");
    // Centred and filling ~80 % of the height (the framing rule uses the box's mid-depth section).
    let centre = Vec2::new((x0 + x1) as f32 / 2.0, (y0 + y1) as f32 / 2.0);
    assert!((centre - Vec2::splat(256.0)).length() < 15.0, "{centre}");
    let fill = (y1 - y0 + 1) as f32 / 512.0;
    assert!((0.7..0.9).contains(&fill), "fill {fill}");
    // Upright: forehead landmark 10 above chin landmark 152; facing: nose tip 4 is visible and nearest.
    let forehead = cam.project(avatar.source.positions[10]).unwrap();
    let chin = cam.project(avatar.source.positions[152]).unwrap();
    assert!(forehead.pixel.y < chin.pixel.y - 300.0);
    let nose = cam.project(avatar.source.positions[4]).unwrap();
    let i = out.index(nose.pixel.x as u32, nose.pixel.y as u32);
    assert!(
        (out.depth[i] - nose.view_depth).abs() < 0.3,
        "{} vs {}",
        out.depth[i],
        nose.view_depth
    );
    let min_depth = out
        .depth
        .iter()
        .zip(&out.triangle)
        .filter(|(_, &t)| t != BACKGROUND)
        .map(|(&d, _)| d)
        .fold(f32::INFINITY, f32::min);
    assert!((min_depth - nose.view_depth).abs() < 0.1);
    // Landmark 33 (the subject's right eye corner, x < 0) appears on the image left, as in a mirror-free photo.
    assert!(cam.project(avatar.source.positions[33]).unwrap().pixel.x < 256.0);
    // Units are cm at ~70 cm distance: 1e-3 cm = 10 µm.
    let (worst, n) = check_reconstruction(&avatar, &cam, &out, 1e-3);
    eprintln!("canonical face: {n} pixels, worst bary reconstruction error {worst:.2e} cm");
}

#[test]
fn suzanne_shared_data_renders_textured_and_reconstructs() {
    let Some(path) = shared_data("avatars/suzanne/glTF/Suzanne.gltf") else {
        return;
    };
    let avatar = load_avatar(&path, &LoadOptions::default()).unwrap();
    let (cam, out) = render_framed(&avatar, "suzanne");
    let (x0, y0, x1, y1) = foreground_box(&out);
    eprintln!("suzanne foreground box x {x0}..{x1}, y {y0}..{y1} of 512");
    let centre = Vec2::new((x0 + x1) as f32 / 2.0, (y0 + y1) as f32 / 2.0);
    assert!((centre - Vec2::splat(256.0)).length() < 20.0, "{centre}");
    // Suzanne is wider than tall: the width limits the framing.
    let fill = (x1 - x0 + 1) as f32 / 512.0;
    assert!((0.7..0.9).contains(&fill), "fill {fill}");
    // Texture is used: the foreground is not a single grey level.
    let fg: Vec<[u8; 3]> = out
        .color
        .iter()
        .zip(&out.triangle)
        .filter(|(_, &t)| t != BACKGROUND)
        .map(|(&c, _)| c)
        .collect();
    assert!(
        fg.iter().any(|c| c[0] != c[1] || c[1] != c[2]),
        "no colour in the textured render"
    );
    let (worst, n) = check_reconstruction(&avatar, &cam, &out, 1e-4);
    eprintln!("suzanne: {n} pixels, worst bary reconstruction error {worst:.2e}");
}
