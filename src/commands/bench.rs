//! `vfad bench`: the figures that matter, printed. Criterion benches (`cargo bench`) hold the
//! comparisons against reference implementations.

use std::time::Instant;

use anyhow::bail;
use vfa_backend::{Image, PixelFormat, Timestamp};

use crate::cli::BenchArgs;
use crate::color::{ColorDecoder, RgbImage};

/// A 1280×720 test frame: the real Azure Kinect JPEG when `../shared/data` is there, else a synthetic
/// textured frame encoded at quality 90 (documented in the output, since timings differ).
pub fn sample_720p_jpeg() -> (Vec<u8>, &'static str) {
    let real = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/k4a/pyk4a-recording/recording.mkv");
    if let Ok(mut reader) = vfa_replay::open_recording(&real) {
        if let Ok(Some(capture)) = reader.next_capture() {
            if let Some(color) = capture.color.filter(|c| c.format == PixelFormat::Mjpeg) {
                return (color.data, "real Azure Kinect 720p MJPEG frame");
            }
        }
    }
    (synthetic_jpeg(1280, 720), "synthetic 720p JPEG (quality 90)")
}

pub fn synthetic_jpeg(width: u32, height: u32) -> Vec<u8> {
    let mut rgb = Vec::with_capacity((width * height * 3) as usize);
    let mut state = 0x2545_f491_u32;
    for y in 0..height {
        for x in 0..width {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            let noise = (state & 31) as u8;
            rgb.extend_from_slice(&[(x % 256) as u8 ^ noise, (y % 256) as u8, ((x + y) % 256) as u8 / 2 + noise]);
        }
    }
    let mut jpeg = Vec::new();
    // Encoding a buffer we just built cannot fail except on allocation.
    let _ = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 90).encode(&rgb, width, height, image::ExtendedColorType::Rgb8);
    jpeg
}

pub(crate) fn time_ms(iterations: u32, mut f: impl FnMut()) -> (f64, f64) {
    f(); // warm-up
    let mut samples: Vec<f64> = (0..iterations)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    samples.sort_by(f64::total_cmp);
    (samples[samples.len() / 2], samples[0])
}

pub fn bench(args: &BenchArgs) -> anyhow::Result<()> {
    match args.what.as_str() {
        "decode" => bench_decode(args.iterations.max(1)),
        "retarget" => super::bench_retarget::bench_retarget(args.iterations.max(1)),
        "bake" => super::bench_bake::bench_bake(),
        "face" => super::bench_face::bench_face(args.iterations.max(1), &args.inference),
        other => bail!("unknown benchmark `{other}`: expected `decode`, `retarget`, `bake` or `face`"),
    }
}

fn bench_decode(iterations: u32) -> anyhow::Result<()> {
    let decoder = ColorDecoder::new();
    let mut out = RgbImage::default();
    let (jpeg, what) = sample_720p_jpeg();
    let mjpeg = Image::new(PixelFormat::Mjpeg, 1280, 720, jpeg, Timestamp::default())?;
    decoder.decode_into(&mjpeg, &mut out)?;
    let (median, best) = time_ms(iterations, || {
        let _ = decoder.decode_into(&mjpeg, &mut out);
    });
    println!("mjpeg 1280x720 → rgb ({what}): median {median:.2} ms, best {best:.2} ms ({:.0} fps single-threaded)", 1e3 / median);
    pillow_reference(&mjpeg.data, iterations, median)?;
    for format in [PixelFormat::Nv12, PixelFormat::Yuy2] {
        let len = format.expected_len(1280, 720).unwrap_or(0);
        let data: Vec<u8> = (0..len).map(|i| (i % 251) as u8).collect();
        let image = Image::new(format, 1280, 720, data, Timestamp::default())?;
        let (median, best) = time_ms(iterations, || {
            let _ = decoder.decode_into(&image, &mut out);
        });
        println!("{} 1280x720 → rgb: median {median:.2} ms, best {best:.2} ms", format.name());
    }
    println!("(comparison with the jpeg-decoder crate on the same frame: `cargo bench --bench decode`)");
    Ok(())
}

/// Runs a Python reference script (`benches/…`, path relative to the workspace) with the Python named by
/// `VFAD_BENCH_PYTHON` (default `python3`), single-threaded BLAS unless `threads` says otherwise. Returns
/// its stdout, or `None` after printing why the reference is skipped and what to install (`needs`).
pub(crate) fn python_reference(script: &str, args: &[&std::ffi::OsStr], threads: usize, needs: &str) -> Option<Vec<u8>> {
    let python = std::env::var("VFAD_BENCH_PYTHON").unwrap_or_else(|_| "python3".to_string());
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(script);
    let output = std::process::Command::new(&python)
        .arg(&script)
        .args(args)
        .env("OMP_NUM_THREADS", threads.max(1).to_string())
        .output();
    match output {
        Ok(output) if output.status.success() => Some(output.stdout),
        Ok(output) => {
            println!(
                "reference skipped: {python} could not run {} ({}); `{python} -m pip install {needs}` or set VFAD_BENCH_PYTHON",
                script.display(),
                String::from_utf8_lossy(&output.stderr).lines().last().unwrap_or("no message")
            );
            None
        }
        Err(e) => {
            println!("reference skipped: cannot run {python}: {e}");
            None
        }
    }
}

/// Decodes the same frame with Pillow (libjpeg-turbo) through `benches/pillow_jpeg.py`, using the Python
/// named by `VFAD_BENCH_PYTHON` (default `python3`), and prints the ratio; skipped with a notice when
/// Pillow is not installed.
fn pillow_reference(jpeg: &[u8], iterations: u32, ours_ms: f64) -> anyhow::Result<()> {
    let dir = tempfile::tempdir()?;
    let frame = dir.path().join("frame.jpg");
    std::fs::write(&frame, jpeg)?;
    let iterations = iterations.to_string();
    let args = [frame.as_os_str(), iterations.as_ref()];
    if let Some(stdout) = python_reference("benches/pillow_jpeg.py", &args, 1, "pillow") {
        let line = String::from_utf8_lossy(&stdout).trim().to_string();
        let median = line.split("median ").nth(1).and_then(|r| r.split(' ').next()).and_then(|v| v.parse::<f64>().ok());
        println!("reference {line}");
        if let Some(pillow_ms) = median {
            println!("ratio pillow/vfad = {:.2}x (above 1: vfad is faster)", pillow_ms / ours_ms);
        }
    }
    Ok(())
}
