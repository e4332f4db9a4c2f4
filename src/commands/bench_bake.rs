//! `vfad bench bake`: the cost of baking 468 controllers on 10k- and 100k-vertex meshes, with
//! potpourri3d's heat-method solver (geometry-central) timed on the same meshes in the same run.
//!
//! The comparison is like for like: both sides factor once and compute 468 single-source distance
//! fields on the same icosphere OBJ; the weight step (k nearest, inverse square) is ours alone and is
//! reported beside it. potpourri3d runs through `geometry/benches/potpourri3d_heat.py` with the Python
//! named by `VFAD_BENCH_PYTHON` (default `python3`); without potpourri3d the reference is skipped with
//! the command that installs it.

use std::path::Path;
use std::time::Instant;

use anyhow::Context;
use vfa_geometry::geodesic::{HeatGeodesics, HeatParams};
use vfa_geometry::shapes::{icosphere, write_obj};

use crate::avatar::bake::apply_interpolation;
use crate::avatar::weights::{nearest_controllers, regulariser_sq};
use crate::avatar::RigParams;

const CONTROLLERS: usize = 468;

/// Icosphere frequencies giving 10,242 and 100,002 vertices.
const SIZES: [u32; 2] = [32, 100];

pub fn bench_bake() -> anyhow::Result<()> {
    let dir = tempfile::tempdir().context("cannot create a temporary directory")?;
    let params = RigParams::default();
    let mut ours = Vec::new();
    for frequency in SIZES {
        let mesh = icosphere(frequency);
        let n = mesh.vertex_count();
        write_obj(&mesh, &dir.path().join(format!("icosphere_{n:06}.obj"))).context("cannot write benchmark mesh")?;
        let sources: Vec<u32> = (0..CONTROLLERS).map(|k| (k * n / CONTROLLERS) as u32).collect();
        for threads in [1usize, 2] {
            let heat_params = HeatParams { time_factor: params.heat_time_factor, threads, ..HeatParams::default() };
            let started = Instant::now();
            let solver = HeatGeodesics::new(&mesh, heat_params)?;
            let factor_s = started.elapsed().as_secs_f64();
            let fields = solver.distances_from_each(&sources)?;
            let geodesic_s = started.elapsed().as_secs_f64();
            let reg = regulariser_sq(params.epsilon_in_edge_lengths, mesh.mean_edge_length());
            let weights_started = Instant::now();
            let (mut weights, unreached) = nearest_controllers(&fields, n, params.controllers_per_vertex, reg);
            let weights_s = weights_started.elapsed().as_secs_f64();
            anyhow::ensure!(unreached.is_empty() && weights.weight.len() == n * params.controllers_per_vertex, "bake of the sphere left vertices unweighted");
            // The default interpolation's extra step: detour ratios and the MLS coefficients.
            let mls_started = Instant::now();
            let controller_positions: Vec<_> = sources.iter().map(|&v| mesh.positions[v as usize]).collect();
            apply_interpolation(params.interpolation, &mut weights, &fields, &mesh.positions, &controller_positions, &[]);
            let mls_s = mls_started.elapsed().as_secs_f64();
            println!(
                "vfad bake {n:>6} vertices, {CONTROLLERS} controllers, {threads} thread(s): factor {factor_s:.3} s, \
                 468 geodesic fields {geodesic_s:.3} s ({:.2} ms/source), weights {weights_s:.3} s, linear MLS {mls_s:.3} s, total {:.3} s",
                (geodesic_s - factor_s) * 1e3 / CONTROLLERS as f64,
                geodesic_s + weights_s + mls_s
            );
            if threads == 1 {
                ours.push((n, geodesic_s));
            }
        }
    }
    reference(dir.path(), &ours)
}

/// Runs potpourri3d on the same OBJ files and prints the ratios.
fn reference(dir: &Path, ours: &[(usize, f64)]) -> anyhow::Result<()> {
    let Some(stdout) = super::bench::python_reference("geometry/benches/potpourri3d_heat.py", &[dir.as_os_str()], 1, "potpourri3d")
    else {
        return Ok(());
    };
    let text = String::from_utf8_lossy(&stdout);
    for line in text.lines() {
        println!("{line}");
        // "... icosphere N v: factor F s, one source S ms, 468 sources B s = ..."
        let vertices = line.split("icosphere ").nth(1).and_then(|r| r.split(' ').next()).and_then(|v| v.parse::<usize>().ok());
        let factor = line.split("factor ").nth(1).and_then(|r| r.split(' ').next()).and_then(|v| v.parse::<f64>().ok());
        let sources = line.split("468 sources ").nth(1).and_then(|r| r.split(' ').next()).and_then(|v| v.parse::<f64>().ok());
        if let (Some(n), Some(factor), Some(sources)) = (vertices, factor, sources) {
            if let Some((_, our_s)) = ours.iter().find(|(m, _)| *m == n) {
                println!(
                    "ratio {n:>6} vertices: potpourri3d factor + 468 fields {:.3} s / vfad {our_s:.3} s (1 thread) = {:.2}x",
                    factor + sources,
                    (factor + sources) / our_s
                );
            }
        }
    }
    Ok(())
}
