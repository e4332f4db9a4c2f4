//! Small smooth functions: weights, value noise, distances to 2-D polygons and polylines.

use glam::{Vec2, Vec3};

/// Hermite smoothstep from `e0` to `e1` (either order: with e0 > e1 it falls).
pub fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// exp(−d²/(2σ²)).
pub fn gauss(d: f32, sigma: f32) -> f32 {
    (-(d * d) / (2.0 * sigma * sigma)).exp()
}

fn hash3(x: i32, y: i32, z: i32, seed: u64) -> f32 {
    let mut h = seed ^ 0x9E37_79B9_7F4A_7C15;
    for v in [x, y, z] {
        h ^= v as u32 as u64;
        h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        h ^= h >> 29;
    }
    h = h.wrapping_mul(0x94D0_49BB_1331_11EB);
    h ^= h >> 32;
    (h >> 40) as f32 / (1u64 << 24) as f32
}

/// Value noise in [0, 1) with one lattice cell per unit of `p`, smoothly interpolated.
pub fn value_noise(p: Vec3, seed: u64) -> f32 {
    let f = p.floor();
    let t = p - f;
    let s = t * t * (Vec3::splat(3.0) - 2.0 * t);
    let (x, y, z) = (f.x as i32, f.y as i32, f.z as i32);
    let mut acc = 0.0;
    for dz in 0..2 {
        for dy in 0..2 {
            for dx in 0..2 {
                let w = (if dx == 1 { s.x } else { 1.0 - s.x })
                    * (if dy == 1 { s.y } else { 1.0 - s.y })
                    * (if dz == 1 { s.z } else { 1.0 - s.z });
                acc += w * hash3(x + dx, y + dy, z + dz, seed);
            }
        }
    }
    acc
}

/// Fractal sum of `octaves` value-noise layers, in [0, 1).
pub fn fbm(p: Vec3, octaves: u32, seed: u64) -> f32 {
    let (mut acc, mut amp, mut norm, mut q) = (0.0, 1.0, 0.0, p);
    for o in 0..octaves {
        acc += amp * value_noise(q, seed.wrapping_add(u64::from(o)));
        norm += amp;
        amp *= 0.5;
        q *= 2.03;
    }
    acc / norm
}

fn segment_distance(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let ab = b - a;
    let t = if ab.length_squared() > 0.0 {
        ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * t)).length()
}

/// Distance to an open polyline.
pub fn polyline_distance(p: Vec2, line: &[Vec2]) -> f32 {
    line.windows(2)
        .map(|w| segment_distance(p, w[0], w[1]))
        .fold(f32::INFINITY, f32::min)
}

/// Signed distance to a closed polygon: negative inside (even-odd rule), positive outside.
pub fn polygon_signed_distance(p: Vec2, poly: &[Vec2]) -> f32 {
    let n = poly.len();
    if n < 3 {
        return f32::INFINITY;
    }
    let mut d = f32::INFINITY;
    let mut inside = false;
    for i in 0..n {
        let a = poly[i];
        let b = poly[(i + 1) % n];
        d = d.min(segment_distance(p, a, b));
        if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x) {
            inside = !inside;
        }
    }
    if inside {
        -d
    } else {
        d
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn smoothstep_and_gauss_values() {
        assert_eq!(smoothstep(0.0, 1.0, 0.5), 0.5);
        assert_eq!(smoothstep(1.0, 0.0, 0.25), 1.0 - smoothstep(0.0, 1.0, 0.25));
        assert!((smoothstep(0.0, 1.0, 0.25) - 0.156_25).abs() < 1e-7);
        assert!((gauss(1.0, 1.0) - (-0.5f32).exp()).abs() < 1e-7);
    }

    #[test]
    fn polygon_distance_of_a_unit_square() {
        let sq = [Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y];
        assert!((polygon_signed_distance(Vec2::splat(0.5), &sq) + 0.5).abs() < 1e-6);
        assert!((polygon_signed_distance(Vec2::new(2.0, 0.5), &sq) - 1.0).abs() < 1e-6);
        assert!((polyline_distance(Vec2::new(0.5, 2.0), &sq[..2]) - 2.0).abs() < 1e-6);
        assert!((polyline_distance(Vec2::new(2.0, 1.0), &sq[..2]) - 2f32.sqrt()).abs() < 1e-6);
    }

    #[test]
    fn value_noise_is_continuous_and_bounded() {
        for i in 0..200 {
            let p = Vec3::new(i as f32 * 0.173, i as f32 * 0.071, 3.3);
            let a = value_noise(p, 1);
            let b = value_noise(p + Vec3::splat(1e-4), 1);
            assert!((0.0..1.0).contains(&a));
            assert!((a - b).abs() < 1e-2);
        }
        // On lattice points the noise is the lattice hash itself.
        assert_eq!(value_noise(Vec3::new(2.0, 3.0, 4.0), 5), hash3(2, 3, 4, 5));
    }
}
