//! Renders the frames of the default replay take: an ellipsoid "head" that turns and bobs in front of a
//! textured wall, as colour JPEGs (640×480) and 16-bit depth PNGs in millimetres from a separate,
//! lower-resolution depth camera (320×240) sitting 32 mm to the colour camera's left, as on an Azure
//! Kinect — so replaying the take exercises registration with a real baseline.
//! `scripts/make-default-take` turns them into `fixtures/takes/default.mcap` with `vfad import-frames`,
//! so the fixture exercises the import path too. Deterministic: the same bytes on every run.
//!
//! Usage: cargo run --release --example fixture_scene -- OUT_DIR [FRAMES]

use std::path::PathBuf;

/// Colour camera: 640×480, fx = fy = 520 px, principal point at the image centre; the scene frame.
const WIDTH: u32 = 640;
const HEIGHT: u32 = 480;
const FOCAL_PX: f64 = 520.0;
/// Depth camera: 320×240, fx = fy = 260 px, same orientation, origin at x = −32 mm in the colour frame
/// (so colour_from_depth translation = (−32, 0, 0) mm).
const DEPTH_WIDTH: u32 = 320;
const DEPTH_HEIGHT: u32 = 240;
const DEPTH_FOCAL_PX: f64 = 260.0;
const DEPTH_ORIGIN_MM: [f64; 3] = [-32.0, 0.0, 0.0];
const WALL_MM: f64 = 1400.0;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out: PathBuf = args.next().ok_or("usage: fixture_scene OUT_DIR [FRAMES]")?.into();
    let frames: usize = args.next().map(|f| f.parse()).transpose()?.unwrap_or(30);
    std::fs::create_dir_all(out.join("color"))?;
    std::fs::create_dir_all(out.join("depth"))?;
    let (cx, cy) = ((f64::from(WIDTH) - 1.0) / 2.0, (f64::from(HEIGHT) - 1.0) / 2.0);
    for frame in 0..frames {
        let t = frame as f64 / frames as f64 * std::f64::consts::TAU;
        // Head centre (mm, camera frame: x right, y down, z forward) and yaw.
        let centre = [60.0 * t.sin(), -10.0 + 15.0 * (2.0 * t).sin(), 750.0 + 40.0 * t.cos()];
        let yaw = 0.35 * t.sin();
        let radii = [85.0, 115.0, 95.0];
        let mut rgb = Vec::with_capacity((WIDTH * HEIGHT * 3) as usize);
        for v in 0..HEIGHT {
            for u in 0..WIDTH {
                let ray = [(f64::from(u) - cx) / FOCAL_PX, (f64::from(v) - cy) / FOCAL_PX, 1.0];
                let color = match hit_ellipsoid([0.0; 3], ray, centre, radii, yaw) {
                    Some((_, shade, local)) => {
                        // Skin tone with darker "eyes" and "mouth" bands so the motion is visible.
                        let feature = (local[1] < -0.15 && local[1] > -0.35 && local[0].abs() > 0.2 && local[0].abs() < 0.55)
                            || (local[1] > 0.35 && local[1] < 0.45 && local[0].abs() < 0.35);
                        let base = if feature { [90.0, 50.0, 45.0] } else { [224.0, 172.0, 140.0] };
                        base.map(|c| c * shade)
                    }
                    None => {
                        let wall = [ray[0] * WALL_MM, ray[1] * WALL_MM];
                        let checker = ((wall[0] / 150.0).floor() + (wall[1] / 150.0).floor()).rem_euclid(2.0);
                        let g = 120.0 + 40.0 * checker;
                        [g, g, g * 1.05]
                    }
                };
                rgb.extend(color.iter().map(|&c| c.clamp(0.0, 255.0) as u8));
            }
        }
        let (dcx, dcy) = ((f64::from(DEPTH_WIDTH) - 1.0) / 2.0, (f64::from(DEPTH_HEIGHT) - 1.0) / 2.0);
        let mut depth = Vec::with_capacity((DEPTH_WIDTH * DEPTH_HEIGHT) as usize);
        for v in 0..DEPTH_HEIGHT {
            for u in 0..DEPTH_WIDTH {
                let ray = [(f64::from(u) - dcx) / DEPTH_FOCAL_PX, (f64::from(v) - dcy) / DEPTH_FOCAL_PX, 1.0];
                let z = hit_ellipsoid(DEPTH_ORIGIN_MM, ray, centre, radii, yaw).map_or(WALL_MM, |(z, _, _)| z);
                // Time-of-flight style noise: a deterministic hash, ±1 mm per metre of distance.
                let noise = ((hash(u, v, frame as u32) % 3) as f64 - 1.0) * z / 1000.0;
                // The outermost border has no depth, like a real sensor's invalid edge.
                let valid = u > 1 && v > 1 && u < DEPTH_WIDTH - 2 && v < DEPTH_HEIGHT - 2;
                depth.push(if valid { (z + noise).round() as u16 } else { 0 });
            }
        }
        let color_path = out.join("color").join(format!("{frame:04}.jpg"));
        let mut jpeg = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 85).encode(&rgb, WIDTH, HEIGHT, image::ExtendedColorType::Rgb8)?;
        std::fs::write(&color_path, jpeg)?;
        let depth_bytes: Vec<u8> = depth.iter().flat_map(|d| d.to_ne_bytes()).collect();
        image::save_buffer(
            out.join("depth").join(format!("{frame:04}.png")),
            &depth_bytes,
            DEPTH_WIDTH,
            DEPTH_HEIGHT,
            image::ExtendedColorType::L16,
        )?;
    }
    println!(
        "wrote {frames} frames to {} (colour intrinsics {FOCAL_PX},{FOCAL_PX},{cx},{cy}; depth {DEPTH_FOCAL_PX},{DEPTH_FOCAL_PX},{},{}; depth origin {:?} mm)",
        out.display(),
        (f64::from(DEPTH_WIDTH) - 1.0) / 2.0,
        (f64::from(DEPTH_HEIGHT) - 1.0) / 2.0,
        DEPTH_ORIGIN_MM
    );
    Ok(())
}

/// Ray from `origin` (direction with z = 1) against an ellipsoid rotated by `yaw` about the vertical axis.
/// Returns the depth (z relative to the origin) of the hit, a Lambert shade, and the hit in the
/// ellipsoid's unit frame.
fn hit_ellipsoid(origin: [f64; 3], ray: [f64; 3], centre: [f64; 3], radii: [f64; 3], yaw: f64) -> Option<(f64, f64, [f64; 3])> {
    let (s, c) = yaw.sin_cos();
    let to_local = |p: [f64; 3]| [c * p[0] - s * p[2], p[1], s * p[0] + c * p[2]];
    let o = to_local([origin[0] - centre[0], origin[1] - centre[1], origin[2] - centre[2]]);
    let d = to_local(ray);
    let (o, d) = ([o[0] / radii[0], o[1] / radii[1], o[2] / radii[2]], [d[0] / radii[0], d[1] / radii[1], d[2] / radii[2]]);
    let a = dot(d, d);
    let b = 2.0 * dot(o, d);
    let k = dot(o, o) - 1.0;
    let disc = b * b - 4.0 * a * k;
    if disc < 0.0 {
        return None;
    }
    let t = (-b - disc.sqrt()) / (2.0 * a);
    let local = [o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]];
    // Normal in local unit frame ~ local point; light from the camera, slightly above.
    let n = local;
    let light = [0.2, -0.4, -1.0];
    let shade = (-(dot(n, light)) / (dot(light, light).sqrt())).clamp(0.15, 1.0);
    Some((t * ray[2], 0.35 + 0.65 * shade, local))
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn hash(u: u32, v: u32, f: u32) -> u32 {
    let mut h = u.wrapping_mul(0x9E37_79B1) ^ v.wrapping_mul(0x85EB_CA77) ^ f.wrapping_mul(0xC2B2_AE3D);
    h ^= h >> 15;
    h = h.wrapping_mul(0x2C1B_3C6D);
    h ^ (h >> 12)
}
