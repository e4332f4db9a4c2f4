//! Rig files and the on-disk rig cache.
//!
//! A rig is keyed by the hex SHA-256 of everything its bake depends on: [`RIG_FORMAT_VERSION`], the source
//! mesh's positions and triangles (little-endian bytes), the controller bindings, and the params as JSON.
//! Cached rigs live as `<key>.json` under the cache directory: `$XDG_CACHE_HOME/vfad/rigs`, else
//! `~/.cache/vfad/rigs` (override with `--cache-dir` or `VFAD_RIG_CACHE_DIR`). A cache file that does not
//! parse or does not match its key is re-baked with a warning, never trusted and never a panic.

use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};
use vfa_geometry::{AvatarMesh, TriMesh};

use super::bake::{bake_rig_with_report, BakeError, BakeReport};
use super::controllers::ControllerSet;
use super::rig::{Rig, RigParams, RIG_FORMAT_VERSION};
use super::weights::UNUSED;

/// Environment variable that overrides the cache directory.
pub const CACHE_DIR_ENV: &str = "VFAD_RIG_CACHE_DIR";

#[derive(Debug, thiserror::Error)]
pub enum RigFileError {
    #[error("{path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("{path}: not a rig file: {source}")]
    Json { path: String, source: serde_json::Error },
    #[error("{path}: {what}")]
    Invalid { path: String, what: String },
}

#[derive(Debug, thiserror::Error)]
pub enum CacheError {
    #[error(transparent)]
    Bake(#[from] BakeError),
    #[error("no rig cache directory: set XDG_CACHE_HOME, HOME or {CACHE_DIR_ENV}, or pass --cache-dir")]
    NoDirectory,
}

/// The cache key of a bake (module doc).
pub fn rig_key(mesh: &TriMesh, controllers: &ControllerSet, params: &RigParams) -> String {
    let mut hash = Sha256::new();
    hash.update(b"vfad-rig\0");
    hash.update(RIG_FORMAT_VERSION.to_le_bytes());
    hash.update((mesh.positions.len() as u64).to_le_bytes());
    for p in &mesh.positions {
        for c in p.to_array() {
            hash.update(c.to_le_bytes());
        }
    }
    hash.update((mesh.triangles.len() as u64).to_le_bytes());
    for t in &mesh.triangles {
        for i in t {
            hash.update(i.to_le_bytes());
        }
    }
    hash.update((controllers.controllers.len() as u64).to_le_bytes());
    for c in &controllers.controllers {
        hash.update(c.landmark.to_le_bytes());
        hash.update(c.vertex.to_le_bytes());
    }
    // Serialising a plain struct of numbers and an enum cannot fail; an empty string would still hash.
    hash.update(serde_json::to_string(params).unwrap_or_default().as_bytes());
    hash.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// Structural checks a rig must pass before anyone indexes with it.
pub fn check_rig(rig: &Rig) -> Result<(), String> {
    if rig.format_version != RIG_FORMAT_VERSION {
        return Err(format!("format_version {} (this build uses {RIG_FORMAT_VERSION})", rig.format_version));
    }
    let n = rig.vertex_count;
    if rig.rest_positions.len() != n {
        return Err(format!("rest_positions has {} entries, vertex_count is {n}", rig.rest_positions.len()));
    }
    let c = rig.controllers.len();
    for (position, controller) in rig.controllers.iter().enumerate() {
        if controller.vertex as usize >= n {
            return Err(format!("controllers[{position}].vertex = {} is out of range ({n} vertices)", controller.vertex));
        }
    }
    for (name, w, bound) in [("weights", &rig.weights, c), ("smoothing", &rig.smoothing, n)] {
        if w.k == 0 || w.controller.len() != n * w.k || w.weight.len() != n * w.k {
            return Err(format!("{name} has k = {} and {}/{} entries, expected k ≥ 1 and {n}·k", w.k, w.controller.len(), w.weight.len()));
        }
        if let Some(i) = w.controller.iter().position(|&j| j != UNUSED && j as usize >= bound) {
            return Err(format!("{name}.controller[{i}] = {} is out of range ({bound})", w.controller[i]));
        }
        if let Some(i) = w.weight.iter().position(|x| !x.is_finite()) {
            return Err(format!("{name}.weight[{i}] is not finite"));
        }
    }
    if let Some(&v) = rig.fallback_vertices.iter().find(|&&v| v as usize >= n) {
        return Err(format!("fallback vertex {v} is out of range ({n} vertices)"));
    }
    let d = rig.depth_range;
    if !(d.near.is_finite() && d.far.is_finite() && d.far > d.near) {
        return Err(format!("depth_range {d:?} is not a finite range with far > near"));
    }
    Ok(())
}

pub fn write_rig(path: &Path, rig: &Rig) -> Result<(), RigFileError> {
    let io = |source| RigFileError::Io { path: path.display().to_string(), source };
    let json = serde_json::to_string(rig).map_err(|source| RigFileError::Json { path: path.display().to_string(), source })?;
    // Write beside the target and rename, so a reader never sees half a file.
    let tmp = path.with_extension(format!("json.tmp-{}", std::process::id()));
    std::fs::write(&tmp, json).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

pub fn read_rig(path: &Path) -> Result<Rig, RigFileError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| RigFileError::Io { path: name.clone(), source })?;
    let rig: Rig = serde_json::from_str(&text).map_err(|source| RigFileError::Json { path: name.clone(), source })?;
    check_rig(&rig).map_err(|what| RigFileError::Invalid { path: name, what })?;
    Ok(rig)
}

/// How [`RigCache::load_or_bake`] got its rig.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CacheOutcome {
    Hit,
    Miss,
    /// A cache file existed but was unreadable or stale; it was baked again and replaced.
    Rebaked,
}

/// A rig from the cache, and what happened.
#[derive(Debug, Clone)]
pub struct CachedRig {
    pub rig: Rig,
    pub outcome: CacheOutcome,
    /// Present when the rig was baked now.
    pub report: Option<BakeReport>,
    pub path: PathBuf,
}

/// A directory of baked rigs.
#[derive(Debug, Clone)]
pub struct RigCache {
    dir: PathBuf,
}

impl RigCache {
    pub fn new(dir: impl Into<PathBuf>) -> RigCache {
        RigCache { dir: dir.into() }
    }

    /// `$VFAD_RIG_CACHE_DIR`, else `$XDG_CACHE_HOME/vfad/rigs`, else `$HOME/.cache/vfad/rigs`.
    pub fn default_dir() -> Option<PathBuf> {
        let var = |name| std::env::var_os(name).filter(|v| !v.is_empty()).map(PathBuf::from);
        var(CACHE_DIR_ENV)
            .or_else(|| var("XDG_CACHE_HOME").map(|d| d.join("vfad/rigs")))
            .or_else(|| var("HOME").map(|d| d.join(".cache/vfad/rigs")))
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn path_for(&self, key: &str) -> PathBuf {
        self.dir.join(format!("{key}.json"))
    }

    /// The cached rig for `key`: `Ok(None)` when absent, `Err` (a message) when present but unusable.
    pub fn load(&self, key: &str) -> Result<Option<Rig>, RigFileError> {
        let path = self.path_for(key);
        if !path.exists() {
            return Ok(None);
        }
        let rig = read_rig(&path)?;
        if rig.key != key {
            return Err(RigFileError::Invalid { path: path.display().to_string(), what: format!("holds key {}", rig.key) });
        }
        Ok(Some(rig))
    }

    /// Stores a rig under its key; returns the path.
    pub fn store(&self, rig: &Rig) -> Result<PathBuf, RigFileError> {
        std::fs::create_dir_all(&self.dir)
            .map_err(|source| RigFileError::Io { path: self.dir.display().to_string(), source })?;
        let path = self.path_for(&rig.key);
        write_rig(&path, rig)?;
        Ok(path)
    }

    /// The cached rig for this bake, or a fresh bake stored in the cache. A failure to store is a
    /// warning: the rig is still returned.
    pub fn load_or_bake(
        &self,
        avatar: &AvatarMesh,
        controllers: &ControllerSet,
        params: &RigParams,
        progress: &dyn Fn(usize, usize),
    ) -> Result<CachedRig, CacheError> {
        let key = rig_key(&avatar.source, controllers, params);
        let path = self.path_for(&key);
        let outcome = match self.load(&key) {
            Ok(Some(rig)) => return Ok(CachedRig { rig, outcome: CacheOutcome::Hit, report: None, path }),
            Ok(None) => CacheOutcome::Miss,
            Err(e) => {
                log::warn!("rig cache: {e}; baking again");
                CacheOutcome::Rebaked
            }
        };
        let (rig, report) = bake_rig_with_report(avatar, controllers, params, progress)?;
        if let Err(e) = self.store(&rig) {
            log::warn!("rig cache: cannot store the baked rig: {e}");
        }
        Ok(CachedRig { rig, outcome, report: Some(report), path })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::avatar::bake::tests::{avatar, slit_controllers, slit_grid};
    use glam::Vec3;

    #[test]
    fn cache_hits_misses_and_rebakes_corrupt_files() {
        let dir = tempfile::tempdir().unwrap();
        let cache = RigCache::new(dir.path().join("rigs"));
        let (p, t) = slit_grid(Vec3::ZERO, 0);
        let a = avatar(p, t);
        let set = slit_controllers(a.source.vertex_count());
        let params = RigParams { render_size: 64, ..RigParams::default() };
        let first = cache.load_or_bake(&a, &set, &params, &|_, _| {}).unwrap();
        assert_eq!(first.outcome, CacheOutcome::Miss);
        assert!(first.path.exists());
        let second = cache.load_or_bake(&a, &set, &params, &|_, _| {}).unwrap();
        assert_eq!(second.outcome, CacheOutcome::Hit);
        assert_eq!(second.rig, first.rig);

        let changed = RigParams { controllers_per_vertex: 4, ..params.clone() };
        let third = cache.load_or_bake(&a, &set, &changed, &|_, _| {}).unwrap();
        assert_eq!(third.outcome, CacheOutcome::Miss);
        assert_ne!(third.rig.key, first.rig.key);
        let mut moved = set.clone();
        moved.controllers[0].vertex += 1;
        assert_ne!(rig_key(&a.source, &moved, &params), first.rig.key, "controllers are part of the key");

        std::fs::write(&first.path, b"{\"format_version\": 1, \"key\": tru").unwrap();
        let rebaked = cache.load_or_bake(&a, &set, &params, &|_, _| {}).unwrap();
        assert_eq!(rebaked.outcome, CacheOutcome::Rebaked);
        assert_eq!(rebaked.rig, first.rig);
        assert_eq!(cache.load_or_bake(&a, &set, &params, &|_, _| {}).unwrap().outcome, CacheOutcome::Hit);

        // A well-formed file with an out-of-range index is unusable too.
        let mut broken = first.rig.clone();
        broken.weights.controller[0] = 1000;
        std::fs::write(&first.path, serde_json::to_string(&broken).unwrap()).unwrap();
        assert_eq!(cache.load_or_bake(&a, &set, &params, &|_, _| {}).unwrap().outcome, CacheOutcome::Rebaked);
    }

    #[test]
    fn rig_file_round_trip_and_errors_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let (p, t) = slit_grid(Vec3::ZERO, 0);
        let a = avatar(p, t);
        let set = slit_controllers(a.source.vertex_count());
        let rig = crate::avatar::bake_rig(&a, &set, &RigParams { render_size: 64, ..RigParams::default() }, &|_, _| {}).unwrap();
        let path = dir.path().join("r.json");
        write_rig(&path, &rig).unwrap();
        assert_eq!(read_rig(&path).unwrap(), rig);
        std::fs::write(&path, b"[1, 2").unwrap();
        let err = read_rig(&path).unwrap_err().to_string();
        assert!(err.contains("r.json: not a rig file"), "{err}");
        let mut bad = rig.clone();
        bad.rest_positions.pop();
        assert!(check_rig(&bad).unwrap_err().contains("rest_positions"));
    }
}
