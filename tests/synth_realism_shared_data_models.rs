//! Does the simulated Kinect's depth look like a real one? The real NFOV-unbinned recording in
//! ../shared/data against a synthetic capture: valid-pixel share, the NFOV hexagon, and the range noise per
//! distance band, estimated the same way on both.

mod common;

use vfa_backend::{BackendOptions, Capture, DEFAULT_CAPTURE_TIMEOUT};

/// Spatial noise estimate per pixel: the depth minus the mean of its 4 neighbours, where the 3×3 patch is
/// smooth (no step over 20 mm). On a plane the neighbours' mean equals the centre, so for independent noise
/// the residual has variance σ²·(1 + 1/4). The real depth engine filters spatially, so this is the noise as
/// the network sees it in one frame, smaller than the device's temporal noise.
fn noise_by_band(depth: &[u16], width: usize, height: usize) -> Vec<(u16, usize, f64)> {
    let bands = [(500u16, 1000u16), (1000, 1500), (1500, 2000), (2000, 2500), (2500, 3000)];
    let mut residuals: Vec<Vec<f64>> = vec![Vec::new(); bands.len()];
    for y in 1..height - 1 {
        for x in 1..width - 1 {
            let at = |dx: i64, dy: i64| depth[(y as i64 + dy) as usize * width + (x as i64 + dx) as usize];
            let c = at(0, 0);
            let patch: Vec<u16> = (-1..=1).flat_map(|dy| (-1..=1).map(move |dx| (dx, dy))).map(|(dx, dy)| at(dx, dy)).collect();
            if patch.iter().any(|&d| d == 0 || (i32::from(d) - i32::from(c)).abs() > 20) {
                continue;
            }
            let mean4 = (f64::from(at(-1, 0)) + f64::from(at(1, 0)) + f64::from(at(0, -1)) + f64::from(at(0, 1))) / 4.0;
            if let Some(b) = bands.iter().position(|&(lo, hi)| c >= lo && c < hi) {
                residuals[b].push(f64::from(c) - mean4);
            }
        }
    }
    bands
        .iter()
        .zip(residuals)
        .map(|(&(lo, _), r)| {
            // RMS, not a median-based estimate: depth is in whole millimetres, so medians of residuals
            // snap to quarter-millimetre steps. Residuals over 5 mm (edges the smoothness test missed) are left out.
            let kept: Vec<f64> = r.into_iter().filter(|v| v.abs() <= 5.0).collect();
            let rms = (kept.iter().map(|v| v * v).sum::<f64>() / kept.len().max(1) as f64).sqrt();
            (lo, kept.len(), rms / 1.25f64.sqrt())
        })
        .collect()
}

fn depth_of(capture: &Capture) -> (Vec<u16>, usize, usize) {
    let d = capture.depth.as_ref().expect("depth");
    (d.as_u16().expect("16-bit").into_owned(), d.width as usize, d.height as usize)
}

/// Share of the corner triangles (outside the NFOV hexagon) that hold depth, and of the image overall.
fn valid_shares(depth: &[u16], width: usize, height: usize) -> (f64, f64) {
    let valid = depth.iter().filter(|&&d| d > 0).count() as f64 / depth.len() as f64;
    let corner: Vec<u16> = (0..height / 8).flat_map(|y| (0..width / 8).map(move |x| depth[y * width + x])).collect();
    let corner_valid = corner.iter().filter(|&&d| d > 0).count() as f64 / corner.len() as f64;
    (valid, corner_valid)
}

#[test]
fn shared_data_synthetic_depth_looks_like_the_real_device_models() {
    let (Some(real_path), Some(models_dir)) = (common::shared_data(common::K4A_RECORDING), common::models_dir()) else {
        return;
    };
    let mut reader = vfa_replay::open_recording(&real_path).unwrap();
    let real = loop {
        let capture = reader.next_capture().unwrap().expect("a capture with depth");
        if capture.depth.is_some() {
            break capture;
        }
    };
    let mut options = BackendOptions::default();
    options.settings.insert("seed".into(), "3".into());
    options.settings.insert("speed".into(), "max".into());
    options.settings.insert("ir".into(), "false".into());
    options.settings.insert("models_dir".into(), models_dir.to_string_lossy().into_owned());
    let mut synth = vfad::registry::open("synth", &options).unwrap();
    synth.start().unwrap();
    let fake = synth.next_capture(DEFAULT_CAPTURE_TIMEOUT).unwrap().unwrap();

    let (real_depth, w, h) = depth_of(&real);
    let (fake_depth, fw, fh) = depth_of(&fake);
    assert_eq!((w, h), (fw, fh), "NFOV unbinned is 640×576 on both");
    let (real_valid, real_corner) = valid_shares(&real_depth, w, h);
    let (fake_valid, fake_corner) = valid_shares(&fake_depth, w, h);
    eprintln!("valid pixels: real {:.3}, synthetic {:.3}; in the top-left corner: real {:.3}, synthetic {:.3}", real_valid, fake_valid, real_corner, fake_corner);
    assert!((real_valid - fake_valid).abs() < 0.1, "valid share {fake_valid:.3} vs real {real_valid:.3}");
    assert!(real_corner < 0.05 && fake_corner < 0.05, "the NFOV hexagon leaves the corners empty on both");

    let real_noise = noise_by_band(&real_depth, w, h);
    let fake_noise = noise_by_band(&fake_depth, w, h);
    for ((lo, n_real, s_real), (_, n_fake, s_fake)) in real_noise.iter().zip(&fake_noise) {
        eprintln!("{lo}–{} mm: real σ {s_real:.2} mm ({n_real} px), synthetic σ {s_fake:.2} mm ({n_fake} px)", lo + 500);
    }
    let mut compared = 0;
    for ((lo, n_real, s_real), (_, n_fake, s_fake)) in real_noise.iter().zip(&fake_noise) {
        if *n_real >= 2000 && *n_fake >= 2000 {
            compared += 1;
            let ratio = s_fake / s_real;
            assert!((0.7..1.4).contains(&ratio), "{lo} mm band: synthetic noise {s_fake:.2} mm vs real {s_real:.2} mm");
        }
    }
    assert!(compared >= 1, "no distance band with enough pixels in both captures");
}
