//! `vfad bake`: bake an avatar's rig into a rig file (through the rig cache), or sample a controller file
//! for an avatar without landmarks (`--emit-controllers`).

use std::io::IsTerminal;
use std::path::Path;
use std::time::Instant;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use vfa_geometry::io::{load_avatar, LoadOptions};
use vfa_geometry::AvatarMesh;

use crate::avatar::bake::bake_rig_with_report;
use crate::avatar::cache::{write_rig, CacheOutcome, RigCache};
use crate::avatar::controllers::ControllerSet;
use crate::avatar::sampling::sample_front_controllers;
use crate::avatar::{Interpolation, RigParams, WeightMetric};
use crate::cli::BakeArgs;

/// Loads an avatar, naming the file in errors.
pub fn open_avatar(path: &Path, load_texture: bool) -> anyhow::Result<AvatarMesh> {
    load_avatar(path, &LoadOptions { load_texture, ..LoadOptions::default() })
        .with_context(|| format!("cannot load avatar {}", path.display()))
}

/// The controller file if given (checked against the avatar), else the canonical face's identity map.
pub fn resolve_controllers(path: Option<&Path>, avatar: &AvatarMesh) -> anyhow::Result<ControllerSet> {
    let mesh = &avatar.source;
    let set = match path {
        Some(p) => {
            let set = ControllerSet::load(p)?;
            set.validate(mesh.vertex_count(), &p.display().to_string())?;
            set
        }
        None => ControllerSet::default_for(mesh.vertex_count(), mesh.triangles.len())?,
    };
    Ok(set)
}

fn progress_bar() -> ProgressBar {
    let bar = ProgressBar::with_draw_target(None, if std::io::stderr().is_terminal() {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    });
    if let Ok(style) = ProgressStyle::with_template("baking {bar:40} {pos}/{len} controllers solved ({elapsed})") {
        bar.set_style(style);
    }
    bar
}

pub fn bake(args: &BakeArgs) -> anyhow::Result<()> {
    let started = Instant::now();
    let avatar = open_avatar(&args.avatar, false)?;
    let file_name = args.avatar.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    if let Some(count) = args.emit_controllers {
        let note = format!(
            "farthest-point sample of {count} camera-facing visible vertices at {size}x{size}: \
             vfad bake --avatar {file_name} --emit-controllers {count} --size {size} --out <file>",
            size = args.size
        );
        let set = sample_front_controllers(&avatar, count, args.size, &note)
            .with_context(|| format!("cannot sample controllers on {}", args.avatar.display()))?;
        set.save(&args.out)?;
        println!("wrote {} controllers for {} ({} source vertices) to {}", count, file_name, set.source_vertex_count, args.out.display());
        return Ok(());
    }
    let controllers = resolve_controllers(args.controllers.as_deref(), &avatar)?;
    let metric = if args.metric == "euclidean" { WeightMetric::Euclidean } else { WeightMetric::Geodesic };
    let interpolation = match (args.interpolation.as_str(), args.mls_ridge) {
        ("linear-mls", None) => Interpolation::LINEAR_MLS,
        ("linear-mls", Some(ridge)) => Interpolation::linear_mls(ridge),
        (_, Some(_)) => anyhow::bail!("--mls-ridge applies to --interpolation linear-mls only"),
        _ => Interpolation::InverseSquare,
    };
    let params = RigParams { metric, interpolation, render_size: args.size, ..RigParams::default() };
    let bar = progress_bar();
    let progress = |done: usize, total: usize| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    };
    let (rig, outcome, report) = if args.no_cache {
        let (rig, report) = bake_rig_with_report(&avatar, &controllers, &params, &progress)?;
        (rig, None, Some(report))
    } else {
        let dir = match &args.cache_dir {
            Some(d) => d.clone(),
            None => RigCache::default_dir().context("no rig cache directory (set HOME or pass --cache-dir or --no-cache)")?,
        };
        let cached = RigCache::new(dir).load_or_bake(&avatar, &controllers, &params, &progress)?;
        (cached.rig, Some((cached.outcome, cached.path)), cached.report)
    };
    bar.finish_and_clear();
    write_rig(&args.out, &rig)?;

    let report_mesh = avatar.report();
    let components: Vec<String> = report_mesh.component_vertex_counts.iter().map(|c| c.to_string()).collect();
    println!(
        "avatar       {} ({} source vertices, {} triangles, {} component(s): {})",
        args.avatar.display(),
        report_mesh.vertex_count,
        report_mesh.triangle_count,
        report_mesh.component_count(),
        components.join(" + ")
    );
    let used = rig.controllers.len();
    let rejected = controllers.controllers.len() - used.min(controllers.controllers.len());
    println!("controllers  {} in set, {used} used, {rejected} rejected (not visible in the source render)", controllers.controllers.len());
    if let Some(report) = &report {
        for r in &report.rejected {
            println!("  rejected   landmark {} (vertex {}): {}", r.landmark, r.vertex, r.reason);
        }
    }
    println!("fallback     {} vertices (components no controller reaches; rigid Euclidean fallback)", rig.fallback_vertices.len());
    println!(
        "weights      {} metric, {} interpolation, {} controllers per vertex, {} smoothing neighbours",
        args.metric, args.interpolation, params.controllers_per_vertex, params.smoothing_neighbours
    );
    println!("depth range  {:.4} .. {:.4} (view depth, source render {}x{})", rig.depth_range.near, rig.depth_range.far, args.size, args.size);
    match &outcome {
        Some((CacheOutcome::Hit, path)) => println!("cache        hit ({})", path.display()),
        Some((CacheOutcome::Miss, path)) => println!("cache        miss, stored ({})", path.display()),
        Some((CacheOutcome::Rebaked, path)) => println!("cache        unusable file re-baked ({})", path.display()),
        None => println!("cache        off"),
    }
    match &report {
        Some(r) => println!("bake time    {:.3} s", r.bake_seconds),
        None => println!("bake time    0 s (cached)"),
    }
    println!("rig          {} (key {}), total {:.3} s", args.out.display(), rig.key, started.elapsed().as_secs_f64());
    Ok(())
}
