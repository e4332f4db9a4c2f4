//! 1280×720 MJPEG → RGB: vfad's decoder (zune-jpeg) side by side with the `jpeg-decoder` crate (the
//! long-standing pure-Rust reference) on the same frame, plus NV12/YUY2 conversion.
//! Prints the ratio after the criterion groups.

use std::time::Instant;

use criterion::{criterion_group, criterion_main, Criterion};
use vfa_backend::{Image, PixelFormat, Timestamp};
use vfad::color::{ColorDecoder, RgbImage};

fn frame() -> Image {
    let (jpeg, what) = vfad::commands::bench::sample_720p_jpeg();
    eprintln!("decode bench input: {what}");
    Image::new(PixelFormat::Mjpeg, 1280, 720, jpeg, Timestamp::default()).expect("720p JPEG")
}

fn reference_decode(data: &[u8]) -> Vec<u8> {
    let mut decoder = jpeg_decoder::Decoder::new(data);
    decoder.decode().expect("reference decodes")
}

fn median_ms(mut f: impl FnMut(), n: usize) -> f64 {
    let mut t: Vec<f64> = (0..n)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[n / 2]
}

fn bench_decode(c: &mut Criterion) {
    let image = frame();
    let decoder = ColorDecoder::new();
    let mut out = RgbImage::default();
    let mut group = c.benchmark_group("mjpeg_1280x720");
    group.sample_size(20);
    group.bench_function("vfad_zune_jpeg", |b| b.iter(|| decoder.decode_into(&image, &mut out).expect("decodes")));
    group.bench_function("reference_jpeg_decoder", |b| b.iter(|| reference_decode(&image.data)));
    group.finish();

    let ours = median_ms(|| decoder.decode_into(&image, &mut out).expect("decodes"), 15);
    let reference = median_ms(|| drop(reference_decode(&image.data)), 15);
    println!("mjpeg 1280x720: vfad {ours:.2} ms, jpeg-decoder {reference:.2} ms, ratio reference/vfad = {:.2}x", reference / ours);

    for format in [PixelFormat::Nv12, PixelFormat::Yuy2] {
        let len = format.expected_len(1280, 720).expect("uncompressed");
        let img = Image::new(format, 1280, 720, (0..len).map(|i| (i % 251) as u8).collect(), Timestamp::default()).expect("valid");
        c.bench_function(&format!("{}_1280x720_to_rgb", format.name()), |b| b.iter(|| decoder.decode_into(&img, &mut out).expect("converts")));
    }
}

criterion_group!(benches, bench_decode);
criterion_main!(benches);
