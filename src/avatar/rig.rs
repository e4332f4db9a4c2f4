//! The baked rig: everything the retarget needs about one avatar, computed once and cached.

use glam::Vec3;
use serde::{Deserialize, Serialize};
use vfa_geometry::camera::Camera;

/// Bump when the layout or meaning of a [`Rig`] changes; cached rigs of another version are re-baked.
/// 2: ε 0.5 → 0.05, separate smoothing ε (0.1), 0 smoothing passes by default.
/// 3: `RigParams::interpolation`; the weights may be linear-precision (MLS) coefficients, some negative.
/// 4: MLS gives way to inverse-square weights at surface gaps (`detour_start`, `detour_end`), and is
///    the default.
pub const RIG_FORMAT_VERSION: u32 = 4;

/// Which distance controller weights are built on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WeightMetric {
    /// Heat-method geodesic distance on the source mesh (the paper's choice).
    Geodesic,
    /// Straight-line distance (the ablation that shows the wave-lip artefact).
    Euclidean,
}

/// How a vertex's displacement is interpolated from its controllers' translations; both are stored as
/// per-slot coefficients in [`VertexWeights`], so the per-frame blend is the same.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Interpolation {
    /// The paper's: the normalised inverse-square weights themselves (Shepard's method).
    InverseSquare,
    /// Moving least squares with a linear basis over the same controllers and weights, gradient ridge
    /// `ridge` (scale-free), negative coefficient mass at most `max_negative_mass` per vertex;
    /// `avatar::linear_precision` explains both. Near a surface gap it gives way to the inverse-square
    /// weights: fully where a nearby controller's surface detour ratio reaches `detour_end`, not at all
    /// below `detour_start` (`avatar::detour`).
    LinearMls { ridge: f32, max_negative_mass: f32, detour_start: f32, detour_end: f32 },
}

impl Interpolation {
    /// MLS with the parameters measured on the oracle (docs/retarget.md): ridge 0.1, negative mass
    /// ≤ 0.25, inverse-square from a detour ratio of 1.3 (none) to 2 (fully). Ridge 0.03 gave Suzanne's
    /// smile 7.0 % against 7.7 %, but the Euclidean wave lip only 30.3 % against 32.1 %.
    pub const LINEAR_MLS: Interpolation = Interpolation::linear_mls(0.1);

    /// MLS with gradient ridge `ridge` and the default negative-mass bound and detour ramp.
    pub const fn linear_mls(ridge: f32) -> Interpolation {
        Interpolation::LinearMls { ridge, max_negative_mass: 0.25, detour_start: 1.3, detour_end: 2.0 }
    }
}

/// Parameters of a bake; part of the cache key.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RigParams {
    /// Controllers per vertex (paper: 10).
    pub controllers_per_vertex: usize,
    pub metric: WeightMetric,
    /// Weight regulariser ε in units of the mean edge length h: w = 1/(d² + (ε·h)²). Default 0.05: a
    /// vertex that is a controller gets ≈ 99 % of its weight from itself (ε = 0.5 gave ≈ 40 % and
    /// averaged every controller with its neighbours: canonical jaw open 12 % → 3 % error without
    /// smoothing). On the canonical face (h ≈ 0.6 cm) 0.05·h ≈ √1e-3, VFA's raw regulariser.
    pub epsilon_in_edge_lengths: f32,
    /// Default [`Interpolation::LINEAR_MLS`], **a deviation from the paper's inverse-square blend**
    /// (kept as [`Interpolation::InverseSquare`]): the same controllers and weights and the same per-frame
    /// cost, but linear fields are reproduced. Oracle (docs/retarget.md): Suzanne smile 12.0 → 7.7 %,
    /// canonical jaw open 2.1 → 1.6 %; the geodesic wave lip 10.8 → 11.8 % (plain MLS, without giving
    /// way at the mouth gap: 16.5 %).
    pub interpolation: Interpolation,
    /// Heat-method time step factor m in t = m·h².
    pub heat_time_factor: f64,
    /// Smoothing neighbours per vertex (paper: 10).
    pub smoothing_neighbours: usize,
    /// Smoothing-weight regulariser in mean edge lengths: w = 1/(d² + (ε_s·h)²) over the neighbours.
    /// Default 0.1 (the self weight ≈ 90 %, near VFA's effectively-identity smoothing).
    pub smoothing_epsilon_in_edge_lengths: f32,
    /// Smoothing passes and λ. **Default 0 passes, a deviation from the paper's 5** (λ stays 0.6): on
    /// every oracle case the passes only add error (canonical jaw open 3.0 % → 7.8 % with 5), the weights
    /// are already smooth, and each pass costs as much as the blend (100 k vertices: ≈ 0.8 ms a pass).
    /// The neighbours are still baked, so `RetargetConfig::smoothing_passes` can turn them on.
    pub smoothing_passes: u32,
    pub smoothing_lambda: f32,
    /// Render size of the source image (the model's resolution).
    pub render_size: u32,
}

impl Default for RigParams {
    fn default() -> Self {
        RigParams {
            controllers_per_vertex: 10,
            metric: WeightMetric::Geodesic,
            epsilon_in_edge_lengths: 0.05,
            interpolation: Interpolation::LINEAR_MLS,
            heat_time_factor: 5.0,
            smoothing_neighbours: 10,
            smoothing_epsilon_in_edge_lengths: 0.1,
            smoothing_passes: 0,
            smoothing_lambda: 0.6,
            render_size: 256,
        }
    }
}

/// One controller: a landmark on the avatar bound to a source vertex.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Controller {
    /// Landmark id (MediaPipe face mesh index, 0..478).
    pub landmark: u32,
    /// The source-mesh vertex it is bound to.
    pub vertex: u32,
    /// Rest position in the avatar's frame and units.
    pub rest_position: Vec3,
    /// Where the controller appears in the source render, pixels (x right, y down, centres at +0.5).
    pub source_pixel: [f32; 2],
}

/// The source render's depth range used to (de)normalise depth: view depth = near + (1 − d)/2·(far − near).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DepthRange {
    pub near: f32,
    pub far: f32,
}

impl DepthRange {
    /// Normalised depth d ∈ [−1, 1] (d = +1 at `near`) → view depth.
    pub fn view_from_normalized(&self, d: f32) -> f32 {
        self.near + (1.0 - d) * 0.5 * (self.far - self.near)
    }

    /// View depth → normalised depth.
    pub fn normalized_from_view(&self, view: f32) -> f32 {
        1.0 - 2.0 * (view - self.near) / (self.far - self.near)
    }
}

/// Per-vertex controller weights, flat: vertex v's k entries are at `v*k .. v*k + k`. Unused slots (a
/// vertex that sees fewer than k controllers) have index `u32::MAX` and weight 0. Weights of a vertex
/// sum to 1; with [`Interpolation::LinearMls`] some may be negative.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct VertexWeights {
    pub k: usize,
    pub controller: Vec<u32>,
    pub weight: Vec<f32>,
}

/// A baked avatar rig.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rig {
    pub format_version: u32,
    /// Hex hash of the source mesh and the params: the cache key.
    pub key: String,
    pub params: RigParams,
    pub vertex_count: usize,
    pub rest_positions: Vec<Vec3>,
    pub controllers: Vec<Controller>,
    pub weights: VertexWeights,
    /// Smoothing neighbours, same flat layout as `weights` (indices are vertices).
    pub smoothing: VertexWeights,
    /// Vertices that no controller reaches geodesically (other components) and how they were weighted.
    pub fallback_vertices: Vec<u32>,
    /// The render camera P (and view) the source image was made with.
    pub camera: Camera,
    pub depth_range: DepthRange,
}
