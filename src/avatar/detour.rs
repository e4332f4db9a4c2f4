//! Surface gaps, from the bake's geodesic fields: where linear-precision (MLS) blending must give way to
//! the inverse-square weights.
//!
//! MLS fits a linear field to a vertex's controllers and so assumes the motion is smooth over their
//! neighbourhood. Across a gap in the surface (the mouth slit, an eyelid, another component) it is not:
//! the lips move apart. Geodesic weights keep the other lip's controllers out of a vertex's set, but the
//! fit still extrapolates the mouth corners' motion onto the lips beside them (oracle wave lip: 10.8 %
//! with inverse-square weights, 16.5 % with plain MLS). A gap shows in the distances: a controller close
//! in space but far along the surface. A vertex's *detour ratio* is the largest geodesic / straight-line
//! distance over the controllers within its neighbourhood (as far away as the farthest of its own k);
//! on a smooth patch it is near 1 (a 90° concave crease gives at most √2), across a slit or onto
//! another component it is large (unreached: infinite).

use glam::Vec3;

use super::rig::VertexWeights;
use super::weights::UNUSED;

/// Per vertex, its detour ratio (module doc); 1 for a vertex without controllers. `fields[c][v]` is the
/// surface distance from controller c to vertex v, `weights` the vertex's own controllers.
pub fn detour_ratios(fields: &[Vec<f64>], positions: &[Vec3], controller_positions: &[Vec3], weights: &VertexWeights) -> Vec<f32> {
    let k = weights.k;
    positions
        .iter()
        .enumerate()
        .map(|(v, &x)| {
            let own = &weights.controller[v * k..v * k + k];
            let radius = own
                .iter()
                .filter(|&&c| c != UNUSED)
                .filter_map(|&c| controller_positions.get(c as usize))
                .map(|p| f64::from(p.distance(x)))
                .fold(0.0, f64::max);
            // Controllers closer than this are the vertex itself (or on it): no direction to detour in.
            let floor = 1e-6 * radius;
            let mut ratio = 1.0f64;
            for (field, p) in fields.iter().zip(controller_positions) {
                let straight = f64::from(p.distance(x));
                if straight <= radius && straight > floor {
                    ratio = ratio.max(field.get(v).copied().unwrap_or(f64::INFINITY) / straight);
                }
            }
            ratio as f32
        })
        .collect()
}

/// The share of its MLS coefficients a vertex with detour ratio `ratio` takes (the rest from its
/// inverse-square weights): 1 up to `start`, falling linearly to 0 at `end`.
pub fn mls_share(ratio: f32, start: f32, end: f32) -> f32 {
    if ratio.is_nan() {
        return 0.0;
    }
    (1.0 - (ratio - start) / (end - start).max(f32::MIN_POSITIVE)).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_slit_shows_as_a_detour_and_a_flat_patch_does_not() {
        // Vertex 0 at the origin with controllers at ±x (along the surface) and one at +y that the surface
        // reaches only the long way round (geodesic 5 for a straight 1), like the other lip.
        let positions = vec![Vec3::ZERO, Vec3::new(0.0, 10.0, 0.0)];
        let controllers = vec![Vec3::X, -Vec3::X, Vec3::Y];
        let fields = vec![vec![1.0, 10.05], vec![1.0, 10.05], vec![5.0, 9.0]];
        // Vertex 0's own set is the two along the surface, so its radius (1) still takes in the third.
        let weights = VertexWeights { k: 2, controller: vec![0, 1, 2, UNUSED], weight: vec![0.5, 0.5, 1.0, 0.0] };
        let r = detour_ratios(&fields, &positions, &controllers, &weights);
        assert!((r[0] - 5.0).abs() < 1e-5, "{r:?}");
        // Vertex 1's one controller is 9 away both ways: no detour.
        assert!((r[1] - 1.0).abs() < 1e-5, "{r:?}");
        // Unreached controllers (another component) are an infinite detour.
        let fields = vec![vec![1.0, 10.05], vec![1.0, 10.05], vec![f64::INFINITY, 9.0]];
        assert!(detour_ratios(&fields, &positions, &controllers, &weights)[0].is_infinite());
    }

    #[test]
    fn share_ramps_from_start_to_end() {
        assert_eq!(mls_share(1.0, 1.3, 2.0), 1.0);
        assert_eq!(mls_share(1.3, 1.3, 2.0), 1.0);
        assert!((mls_share(1.65, 1.3, 2.0) - 0.5).abs() < 1e-6);
        assert_eq!(mls_share(2.0, 1.3, 2.0), 0.0);
        assert_eq!(mls_share(f32::INFINITY, 1.3, 2.0), 0.0);
        assert_eq!(mls_share(f32::NAN, 1.3, 2.0), 0.0);
    }
}
