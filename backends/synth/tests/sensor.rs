//! The Azure Kinect simulation against geometry computed independently (f64 ray casts with the
//! calibration's own projection).

#![allow(clippy::unwrap_used)] // tests may abort on unexpected failures

mod sensor_support;

use glam::{DVec3, Vec3};
use sensor_support::{empty_room_frame, sphere_frame};
use vfa_backend::calibration::{CameraId, ColorResolution, DepthMode, Extrinsics};
use vfa_backend::{Capture, PixelFormat};
use vfa_synth::sensor::{
    synthetic_calibration, synthetic_calibration_json, KinectSimulator, SensorOptions,
    SYNTHETIC_SERIAL,
};

fn depth_values(capture: &Capture) -> Vec<u16> {
    capture
        .depth
        .as_ref()
        .unwrap()
        .as_u16()
        .unwrap()
        .into_owned()
}

fn apply_f64(e: &Extrinsics, p: DVec3) -> DVec3 {
    let r = e.rotation.map(f64::from);
    let t = e.translation_mm.map(f64::from);
    DVec3::new(
        r[0] * p.x + r[1] * p.y + r[2] * p.z + t[0],
        r[3] * p.x + r[4] * p.y + r[5] * p.z + t[1],
        r[6] * p.x + r[7] * p.y + r[8] * p.z + t[2],
    )
}

#[test]
fn sensor_calibration_parses_and_round_trips_points() {
    let cal = synthetic_calibration();
    assert_eq!(
        (cal.depth_mode, cal.color_resolution),
        (DepthMode::NfovUnbinned, ColorResolution::R720p)
    );
    assert_eq!(
        (cal.depth.intrinsics.width, cal.depth.intrinsics.height),
        (640, 576)
    );
    assert_eq!(
        (cal.color.intrinsics.width, cal.color.intrinsics.height),
        (1280, 720)
    );
    assert_eq!(
        cal.factory_json.as_deref(),
        Some(synthetic_calibration_json().as_str())
    );
    assert!(synthetic_calibration_json().contains(SYNTHETIC_SERIAL));
    // Mode intrinsics by hand (azure-kinect.md §6.3): fx' = fx·1024, cx' = cx·1024 − 192 − 0.5, etc.
    let d = cal.depth.intrinsics;
    assert!(
        (d.fx - 0.49245 * 1024.0).abs() < 1e-3 && (d.cx - (0.50894 * 1024.0 - 192.5)).abs() < 1e-3,
        "{d:?}"
    );
    let c = cal.color.intrinsics;
    assert!(
        (c.fy - 0.63885 * 960.0).abs() < 1e-3 && (c.cy - (0.50512 * 960.0 - 120.5)).abs() < 1e-3,
        "{c:?}"
    );
    assert_eq!(
        c.metric_radius, 1.7,
        "MetricRadius 0 is replaced like libk4a does"
    );

    // Colour sits ~32 mm to the depth camera's −x, tilted ~5.8° about x.
    let color_from_depth = cal.extrinsics(CameraId::Depth, CameraId::Color);
    assert!(
        (color_from_depth.translation_mm[0] + 31.96).abs() < 0.01,
        "{color_from_depth:?}"
    );
    let tilt = color_from_depth.rotation[7].asin().to_degrees();
    assert!((tilt.abs() - 5.8).abs() < 0.05, "{tilt}");
    // Rotations are orthonormal (the IMU ones too).
    for e in [color_from_depth, cal.gyro_from_depth, cal.accel_from_depth] {
        let r = e.rotation;
        for (i, j) in [(0, 0), (0, 1), (1, 1), (1, 2), (2, 2), (0, 2)] {
            let dot: f32 = (0..3).map(|k| r[3 * i + k] * r[3 * j + k]).sum();
            assert!((dot - if i == j { 1.0 } else { 0.0 }).abs() < 1e-5, "{r:?}");
        }
    }

    // Every pixel of both cameras unprojects, and re-projects onto itself.
    for intr in [d, c] {
        for v in (0..intr.height).step_by(7) {
            for u in (0..intr.width).step_by(7) {
                let p = intr
                    .unproject([u as f32, v as f32], 1000.0)
                    .unwrap_or_else(|| panic!("{u},{v} has no ray"));
                let back = intr.project(p).unwrap();
                assert!(
                    (back[0] - u as f32).abs() < 1e-2 && (back[1] - v as f32).abs() < 1e-2,
                    "{u},{v} -> {back:?}"
                );
            }
        }
    }
    // A point seen by both cameras: depth → colour → depth is the identity.
    let p = [120.0, -80.0, 900.0];
    let q = cal
        .extrinsics(CameraId::Color, CameraId::Depth)
        .apply(color_from_depth.apply(p));
    assert!(p.iter().zip(q).all(|(a, b)| (a - b).abs() < 1e-3));
}

#[test]
fn sensor_wall_depth_matches_the_plane_within_noise() {
    let cal = synthetic_calibration();
    let mut sim = KinectSimulator::new(cal.clone(), 11).unwrap();
    let wall_z_mm = f64::from(sim.room().layout.wall_z_m) * 1000.0;
    let capture = sim.capture(&empty_room_frame(), 0).unwrap();
    let depth = depth_values(&capture);
    let d = cal.depth.intrinsics;
    let depth_from_color = cal.extrinsics(CameraId::Color, CameraId::Depth);
    let color_from_depth = cal.extrinsics(CameraId::Depth, CameraId::Color);
    // The wall is the plane z = wall_z in the colour frame; intersect each depth ray with it in f64.
    let origin_c = apply_f64(&color_from_depth, DVec3::ZERO);
    let mut residuals = Vec::new();
    for v in (250..330).step_by(2) {
        for u in (200..300).step_by(2) {
            let ray = d.unproject_to_ray([u as f32, v as f32]).unwrap();
            let dir_d = DVec3::new(f64::from(ray[0]), f64::from(ray[1]), 1.0);
            let dir_c = apply_f64(&color_from_depth, dir_d) - origin_c;
            let s = (wall_z_mm - origin_c.z) / dir_c.z;
            let expect_z = apply_f64(&depth_from_color, origin_c + s * dir_c).z;
            assert!((expect_z - s).abs() < 1e-6 * s); // z along a (x, y, 1) ray is the ray parameter
            let got = depth[(v * d.width + u) as usize];
            assert!(got > 0, "wall pixel {u},{v} invalid");
            residuals.push(f64::from(got) - expect_z);
        }
    }
    let n = residuals.len() as f64;
    let mean = residuals.iter().sum::<f64>() / n;
    let sd = (residuals.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / n).sqrt();
    // σ = base + relative·z (the default model, fitted to the real recording), plus 1/√12 mm of rounding
    // to whole millimetres.
    let model = vfa_synth::sensor::DepthModel::default();
    let sigma = (f64::from(model.noise_base_mm) + f64::from(model.noise_relative) * wall_z_mm)
        .hypot(1.0 / 12f64.sqrt());
    assert!(mean.abs() < 0.3, "bias {mean} mm");
    assert!(
        (sd / sigma - 1.0).abs() < 0.1,
        "σ {sd} mm, expected {sigma}"
    );
}

#[test]
fn sensor_sphere_pixels_read_the_depth_of_the_point_that_projects_there() {
    let cal = synthetic_calibration();
    let mut sim = KinectSimulator::new(cal.clone(), 3).unwrap();
    let (r, dist) = (0.12_f64, 0.7_f64);
    let capture = sim
        .capture(&sphere_frame(r as f32, dist as f32), 0)
        .unwrap();
    let depth = depth_values(&capture);
    let d = cal.depth.intrinsics;
    let depth_from_color = cal.extrinsics(CameraId::Color, CameraId::Depth);
    let centre = apply_f64(&depth_from_color, DVec3::new(0.0, 0.0, dist * 1000.0));
    let radius = r * 1000.0;
    let (mut checked, mut within) = (0, 0);
    // Points on the sphere facing the depth camera, at most 55° off the line of sight.
    for i in 0..400 {
        let (a, b) = (
            (i % 20) as f64 / 19.0 * 1.8 - 0.9,
            (i / 20) as f64 / 19.0 * 1.8 - 0.9,
        );
        let toward_camera = -centre.normalize();
        let side = DVec3::Y.cross(toward_camera).normalize();
        let up = toward_camera.cross(side);
        let n = (toward_camera + a * side + b * up).normalize();
        if n.dot(toward_camera) < 0.57 {
            continue;
        }
        let p = centre + radius * n;
        let px = d.project([p.x as f32, p.y as f32, p.z as f32]).unwrap();
        let (u, v) = (px[0].round(), px[1].round());
        // Independent ray cast of that pixel's ray against the sphere.
        let ray = d.unproject_to_ray([u, v]).unwrap();
        let dir = DVec3::new(f64::from(ray[0]), f64::from(ray[1]), 1.0);
        let (bq, cq) = (
            -2.0 * dir.dot(centre),
            centre.length_squared() - radius * radius,
        );
        let aq = dir.length_squared();
        let expect = (-bq - (bq * bq - 4.0 * aq * cq).sqrt()) / (2.0 * aq);
        let got = f64::from(depth[(v as u32 * d.width + u as u32) as usize]);
        checked += 1;
        // The mesh is a 64-segment tessellation: chords sag up to r·(1 − cos(π/64)) ≈ 0.14 mm. 4σ + sag.
        let tolerance = 4.0 * (1.0 + 0.0015 * expect) + 0.2 + 0.5;
        if got > 0.0 && (got - expect).abs() < tolerance {
            within += 1;
        }
    }
    assert!(checked > 150, "{checked}");
    assert!(within as f64 >= 0.98 * checked as f64, "{within}/{checked}");
}

#[test]
fn sensor_colour_is_a_1280x720_jpeg_and_depth_ir_have_device_sizes() {
    let mut sim = KinectSimulator::new(synthetic_calibration(), 5).unwrap();
    let capture = sim.capture(&sphere_frame(0.1, 0.75), 0).unwrap();
    let color = capture.color.as_ref().unwrap();
    assert_eq!(
        (color.format, color.width, color.height),
        (PixelFormat::Mjpeg, 1280, 720)
    );
    assert_eq!(&color.data[..2], &[0xFF, 0xD8], "JPEG SOI");
    let decoded = image::load_from_memory_with_format(&color.data, image::ImageFormat::Jpeg)
        .unwrap()
        .into_rgb8();
    assert_eq!(decoded.dimensions(), (1280, 720));
    // The sphere is centred on the optical axis: the centre pixel shows its (skin-like, reddish) texture,
    // lit, not the grey wall and not black.
    let cal = sim.calibration().color.intrinsics;
    let centre = cal.project([0.0, 0.0, 650.0]).unwrap();
    let p = decoded.get_pixel(centre[0] as u32, centre[1] as u32).0;
    assert!(p[0] > 60 && p[0] > p[2] + 15, "{p:?}");
    let depth = capture.depth.as_ref().unwrap();
    assert_eq!(
        (depth.format, depth.width, depth.height, depth.data.len()),
        (PixelFormat::Depth16, 640, 576, 640 * 576 * 2)
    );
    let ir = capture.ir.as_ref().unwrap();
    assert_eq!(
        (ir.format, ir.width, ir.height),
        (PixelFormat::Ir16, 640, 576)
    );
    // IR ≈ albedo / z²: the sphere (0.65 m) is brighter than the wall (> 2 m) despite similar albedo.
    let d = sim.calibration().depth.intrinsics;
    let ir_at = |p: [f32; 3]| {
        let px = d.project(p).unwrap();
        ir.u16_at(px[0] as u32, px[1] as u32).unwrap()
    };
    let depth_from_color = sim
        .calibration()
        .extrinsics(CameraId::Color, CameraId::Depth);
    let sphere_ir = ir_at(depth_from_color.apply([0.0, 0.0, 650.0]));
    let wall_ir = ir_at(depth_from_color.apply([-500.0, 300.0, 2000.0]));
    assert!(
        sphere_ir > 3 * wall_ir && wall_ir > 0,
        "{sphere_ir} vs {wall_ir}"
    );

    let without_ir = SensorOptions {
        with_ir: false,
        ..SensorOptions::default()
    };
    let mut sim = KinectSimulator::with_options(synthetic_calibration(), 5, without_ir).unwrap();
    assert!(sim
        .capture(&sphere_frame(0.1, 0.75), 0)
        .unwrap()
        .ir
        .is_none());
}

#[test]
fn sensor_timestamps_step_33333_us_and_noise_is_seeded() {
    let mut sim = KinectSimulator::new(synthetic_calibration(), 9).unwrap();
    let frame = sphere_frame(0.1, 0.8);
    let captures: Vec<Capture> = (0..3).map(|i| sim.capture(&frame, i).unwrap()).collect();
    for (i, c) in captures.iter().enumerate() {
        let (color, depth) = (
            c.color.as_ref().unwrap().timestamp,
            c.depth.as_ref().unwrap().timestamp,
        );
        assert_eq!(
            color.device_ns, depth.device_ns,
            "colour and depth share the device time"
        );
        assert_eq!(depth.device_ns, i as u64 * 33_333_000);
        assert!(depth.host_ns > 0);
    }
    assert!(
        captures[1].depth.as_ref().unwrap().timestamp.host_ns
            <= captures[2].depth.as_ref().unwrap().timestamp.host_ns
    );
    // Same seed and index → identical images; another index → other noise.
    let mut again = KinectSimulator::new(synthetic_calibration(), 9).unwrap();
    let repeat = again.capture(&frame, 1).unwrap();
    assert_eq!(
        repeat.depth.as_ref().unwrap().data,
        captures[1].depth.as_ref().unwrap().data
    );
    assert_eq!(
        repeat.color.as_ref().unwrap().data,
        captures[1].color.as_ref().unwrap().data
    );
    assert_ne!(
        captures[0].depth.as_ref().unwrap().data,
        captures[1].depth.as_ref().unwrap().data
    );
}

#[test]
fn sensor_invalid_regions_hexagon_grazing_edges_and_range() {
    let cal = synthetic_calibration();
    let mut sim = KinectSimulator::new(cal.clone(), 4).unwrap();
    let capture = sim.capture(&sphere_frame(0.12, 0.7), 0).unwrap();
    let depth = depth_values(&capture);
    let (w, h) = (640usize, 576usize);
    let at = |u: usize, v: usize| depth[v * w + u];
    // Outside the NFOV hexagon: the image corners.
    for (u, v) in [
        (0, 0),
        (w - 1, 0),
        (0, h - 1),
        (w - 1, h - 1),
        (60, 40),
        (590, 530),
    ] {
        assert_eq!(at(u, v), 0, "corner {u},{v}");
    }
    // The left and right vertices of the hexagon reach the image edges around row 295.
    assert!(at(2, 295) > 0 && at(w - 3, 295) > 0);
    let d = cal.depth.intrinsics;
    let depth_from_color = cal.extrinsics(CameraId::Color, CameraId::Depth);
    let centre = depth_from_color.apply([0.0, 0.0, 700.0]);
    let c = d.project(centre).unwrap();
    // Walk right from the sphere's centre: valid sphere, an invalid band (grazing + flying pixels),
    // valid wall again.
    let row = c[1].round() as usize;
    let start = c[0].round() as usize;
    let values: Vec<u16> = (start..start + 160).map(|u| at(u, row)).collect();
    let first_gap = values
        .iter()
        .position(|&z| z == 0)
        .expect("an invalid band at the silhouette");
    let after = values[first_gap..]
        .iter()
        .position(|&z| z > 1500)
        .expect("the wall after the band")
        + first_gap;
    assert!(
        values[..first_gap].iter().all(|&z| (500..800).contains(&z)),
        "{values:?}"
    );
    assert!(after - first_gap >= 2, "band of {} px", after - first_gap);
    // Everything valid lies in the operating range.
    assert!(depth.iter().all(|&z| z == 0 || (500..=3860).contains(&z)));
    let valid = depth.iter().filter(|&&z| z > 0).count() as f64 / depth.len() as f64;
    assert!((0.70..0.90).contains(&valid), "valid fraction {valid}");

    // A sphere nearer than 0.5 m is out of range.
    let mut near = KinectSimulator::new(cal, 4).unwrap();
    let capture = near.capture(&sphere_frame(0.1, 0.42), 0).unwrap();
    let depth = depth_values(&capture);
    assert_eq!(depth[row * w + start], 0);
}

#[test]
fn sensor_colour_visibility_uses_the_z_buffer() {
    let mut sim = KinectSimulator::new(synthetic_calibration(), 2).unwrap();
    let frame = sphere_frame(0.1, 0.7);
    sim.capture(&frame, 0).unwrap();
    let front = Vec3::new(0.0, 0.0, 0.6); // the sphere's nearest point
    let back = Vec3::new(0.0, 0.0, 0.8); // hidden behind it
    let off_image = Vec3::new(3.0, 0.0, 0.5); // outside the field of view
    assert_eq!(
        sim.color_visibility(&[front, back, off_image], 0.005),
        vec![true, false, false]
    );
}

/// Figures for the report: valid fraction, flat-patch noise, render time; writes PNGs to look at into
/// `$VFA_SYNTH_REPORT_DIR` when set. Run with `cargo test --release -p vfa-synth --test sensor -- --ignored`.
#[test]
#[ignore]
fn sensor_report_figures() {
    let mut sim = KinectSimulator::new(synthetic_calibration(), 1).unwrap();
    let frame = sphere_frame(0.1, 0.7);
    sim.capture(&frame, 0).unwrap();
    let n = 10;
    let start = std::time::Instant::now();
    let mut last = None;
    for i in 1..=n {
        last = Some(sim.capture(&frame, i).unwrap());
    }
    let ms = start.elapsed().as_secs_f64() * 1000.0 / n as f64;
    println!("last capture stages: {:?}", sim.last_timings());
    let capture = last.unwrap();
    let depth = depth_values(&capture);
    let valid = depth.iter().filter(|&&z| z > 0).count() as f64 / depth.len() as f64;
    // Flat-patch noise exactly as for the real recording: 11×11 patches, plane fit, residual σ.
    let mut sigmas = Vec::new();
    for py in (20..556).step_by(30) {
        for px in (20..620).step_by(30) {
            let pts: Vec<(f64, f64, f64)> = (py - 5..=py + 5)
                .flat_map(|y| (px - 5..=px + 5).map(move |x| (x, y)))
                .map(|(x, y)| (x as f64, y as f64, f64::from(depth[y * 640 + x])))
                .filter(|p| p.2 > 0.0)
                .collect();
            if pts.len() < 121 {
                continue;
            }
            let m = pts.len() as f64;
            let (sx, sy, sz) = (
                pts.iter().map(|p| p.0).sum::<f64>() / m,
                pts.iter().map(|p| p.1).sum::<f64>() / m,
                pts.iter().map(|p| p.2).sum::<f64>() / m,
            );
            let (mut sxx, mut syy, mut sxy, mut sxz, mut syz) = (0.0, 0.0, 0.0, 0.0, 0.0);
            for p in &pts {
                let (dx, dy, dz) = (p.0 - sx, p.1 - sy, p.2 - sz);
                sxx += dx * dx;
                syy += dy * dy;
                sxy += dx * dy;
                sxz += dx * dz;
                syz += dy * dz;
            }
            let det = sxx * syy - sxy * sxy;
            let (a, b) = ((sxz * syy - syz * sxy) / det, (syz * sxx - sxz * sxy) / det);
            let ss: f64 = pts
                .iter()
                .map(|p| (p.2 - sz - a * (p.0 - sx) - b * (p.1 - sy)).powi(2))
                .sum();
            sigmas.push(((ss / (m - 3.0)).sqrt(), sz));
        }
    }
    sigmas.sort_by(|a, b| a.0.total_cmp(&b.0));
    let q = |f: f64| sigmas[(f * sigmas.len() as f64) as usize];
    println!(
        "render {ms:.1} ms/frame; depth valid fraction {valid:.3}; patches {}",
        sigmas.len()
    );
    for f in [0.1, 0.25, 0.5, 0.75] {
        let (s, z) = q(f);
        println!("  patch σ quantile {f}: {s:.2} mm at z {z:.0} mm");
    }
    assert!((0.6..0.95).contains(&valid));
    if let Ok(dir) = std::env::var("VFA_SYNTH_REPORT_DIR") {
        let dir = std::path::PathBuf::from(dir);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("color.jpg"), &capture.color.as_ref().unwrap().data).unwrap();
        image::load_from_memory(&capture.color.as_ref().unwrap().data)
            .unwrap()
            .save(dir.join("color.png"))
            .unwrap();
        let max = 2800.0;
        let vis: Vec<u8> = depth
            .iter()
            .map(|&z| {
                if z == 0 {
                    0
                } else {
                    (255.0 * (1.0 - (f32::from(z) / max).min(1.0))) as u8 + 20
                }
            })
            .collect();
        image::save_buffer(
            dir.join("depth.png"),
            &vis,
            640,
            576,
            image::ExtendedColorType::L8,
        )
        .unwrap();
        let ir = capture.ir.as_ref().unwrap().as_u16().unwrap().into_owned();
        let ir8: Vec<u8> = ir
            .iter()
            .map(|&v| (f32::from(v) / 8.0).min(255.0) as u8)
            .collect();
        image::save_buffer(
            dir.join("ir.png"),
            &ir8,
            640,
            576,
            image::ExtendedColorType::L8,
        )
        .unwrap();
    }
}
