//! The software renderer on a 100k-triangle sphere at 512² (the goal the renderer was written to:
//! well under 100 ms), and on 10k triangles at 256² (the model's source render size).

use criterion::{criterion_group, criterion_main, Criterion};
use glam::Vec3;
use vfa_geometry::camera::{look_at, Camera};
use vfa_geometry::render::{render_into, RenderMesh, RenderOutput, RenderSettings};
use vfa_geometry::shapes::icosphere;
use vfa_geometry::TriMesh;

fn bench_one(c: &mut Criterion, name: &str, mesh: &TriMesh, size: u32) {
    let normals = mesh.vertex_normals();
    let render_mesh = RenderMesh {
        positions: &mesh.positions,
        normals: &normals,
        uvs: &[],
        colors: &[],
        triangles: &mesh.triangles,
        texture: None,
    };
    let camera = Camera::perspective(0.6, size, size, 0.1, 100.0, look_at(Vec3::new(0.0, 0.0, 3.6), Vec3::ZERO, Vec3::Y))
        .expect("valid camera");
    let mut out = RenderOutput::new(size, size);
    c.bench_function(name, |b| {
        b.iter(|| render_into(&render_mesh, &camera, &RenderSettings::default(), &mut out).expect("renders"))
    });
}

fn benches(c: &mut Criterion) {
    // Frequency 71: 20·71² = 100,820 triangles; 23: 10,580.
    bench_one(c, "render_100k_triangles_512", &icosphere(71), 512);
    bench_one(c, "render_10k_triangles_256", &icosphere(23), 256);
}

criterion_group! {
    name = render;
    config = Criterion::default().sample_size(20);
    targets = benches
}
criterion_main!(render);
