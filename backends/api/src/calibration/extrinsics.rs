//! Rigid transforms between the device's frames (azure-kinect.md §6.5, `extrinsic_transformation.c`).

use super::types::Extrinsics;

impl Extrinsics {
    pub const IDENTITY: Extrinsics =
        Extrinsics { rotation: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0], translation_mm: [0.0; 3] };

    /// `self ∘ first`: the transform that applies `first`, then `self` (the matrix product self·first).
    /// So `c_from_b.compose(&b_from_a)` is `c_from_a`.
    pub fn compose(&self, first: &Extrinsics) -> Extrinsics {
        let a = &self.rotation;
        let b = &first.rotation;
        let mut rotation = [0.0_f32; 9];
        for (i, out) in rotation.iter_mut().enumerate() {
            let (row, col) = (i / 3, i % 3);
            *out = a[row * 3] * b[col] + a[row * 3 + 1] * b[3 + col] + a[row * 3 + 2] * b[6 + col];
        }
        let t = self.rotate(first.translation_mm);
        Extrinsics {
            rotation,
            translation_mm: [
                t[0] + self.translation_mm[0],
                t[1] + self.translation_mm[1],
                t[2] + self.translation_mm[2],
            ],
        }
    }

    /// The inverse transform (Rᵀ, −Rᵀ·t); R is assumed orthonormal, as factory calibrations are.
    pub fn inverse(&self) -> Extrinsics {
        let r = &self.rotation;
        let rotation = [r[0], r[3], r[6], r[1], r[4], r[7], r[2], r[5], r[8]];
        let inverse_rotation = Extrinsics { rotation, translation_mm: [0.0; 3] };
        let t = inverse_rotation.rotate(self.translation_mm);
        Extrinsics { rotation, translation_mm: [-t[0], -t[1], -t[2]] }
    }

    /// y = R·x + t.
    pub fn apply(&self, point_mm: [f32; 3]) -> [f32; 3] {
        let r = self.rotate(point_mm);
        [r[0] + self.translation_mm[0], r[1] + self.translation_mm[1], r[2] + self.translation_mm[2]]
    }

    /// R·v (no translation), e.g. for directions or IMU vectors.
    pub fn rotate(&self, v: [f32; 3]) -> [f32; 3] {
        let r = &self.rotation;
        [
            r[0] * v[0] + r[1] * v[1] + r[2] * v[2],
            r[3] * v[0] + r[4] * v[1] + r[5] * v[2],
            r[6] * v[0] + r[7] * v[1] + r[8] * v[2],
        ]
    }
}

impl Default for Extrinsics {
    fn default() -> Self {
        Extrinsics::IDENTITY
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rotation about z by `a` radians then about x by `b`, with a translation — built independently.
    fn sample(a: f64, b: f64, t: [f32; 3]) -> Extrinsics {
        let (ca, sa, cb, sb) = (a.cos(), a.sin(), b.cos(), b.sin());
        let rz = [[ca, -sa, 0.0], [sa, ca, 0.0], [0.0, 0.0, 1.0]];
        let rx = [[1.0, 0.0, 0.0], [0.0, cb, -sb], [0.0, sb, cb]];
        let mut rotation = [0.0_f32; 9];
        for i in 0..3 {
            for j in 0..3 {
                rotation[i * 3 + j] = (0..3).map(|k| rx[i][k] * rz[k][j]).sum::<f64>() as f32;
            }
        }
        Extrinsics { rotation, translation_mm: t }
    }

    fn close(a: [f32; 3], b: [f32; 3], tol: f32) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
    }

    #[test]
    fn compose_applies_right_operand_first() {
        let ab = sample(0.3, -0.2, [10.0, -20.0, 5.0]);
        let bc = sample(-1.1, 0.7, [-3.0, 4.0, 100.0]);
        let p = [123.0, -45.0, 678.0];
        let ac = bc.compose(&ab);
        assert!(close(ac.apply(p), bc.apply(ab.apply(p)), 1e-3));
        // A known case: rotate 90° about z, then translate.
        let rot = Extrinsics { rotation: [0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0], translation_mm: [0.0; 3] };
        let shift = Extrinsics { translation_mm: [1.0, 2.0, 3.0], ..Extrinsics::IDENTITY };
        assert_eq!(shift.compose(&rot).apply([1.0, 0.0, 0.0]), [1.0, 3.0, 3.0]);
        assert_eq!(rot.compose(&shift).apply([1.0, 0.0, 0.0]), [-2.0, 2.0, 3.0]);
    }

    #[test]
    fn inverse_undoes_apply() {
        let e = sample(0.9, 0.4, [-32.08, -2.2, 3.88]);
        let p = [500.0, -250.0, 1500.0];
        assert!(close(e.inverse().apply(e.apply(p)), p, 1e-3));
        let id = e.compose(&e.inverse());
        assert!(id.rotation.iter().zip(Extrinsics::IDENTITY.rotation).all(|(a, b)| (a - b).abs() < 1e-6));
        assert!(close(id.translation_mm, [0.0; 3], 1e-5));
        assert_eq!(Extrinsics::IDENTITY.apply(p), p);
        assert_eq!(Extrinsics::default(), Extrinsics::IDENTITY);
    }
}
