//! Per-vertex blending of controller translations and the smoothing passes (network.md §2.3 steps 6–7).
//!
//! Layout: the rig's flat k-slot arrays, sanitised once so the per-frame loops have no branches — an
//! unused or out-of-range slot points at entry 0 with weight 0 — and renormalised to sum 1. Translations
//! are `Vec3A` (16-byte, SIMD lanes) so a slot is one load and one fused multiply-add.

use glam::{Mat3A, Vec3, Vec3A, Vec4};

use super::rigid::RigidMotion;
use crate::avatar::VertexWeights;

/// An index type of a [`WeightTable`]: `u16` for controller tables (K ≤ 65 536: half the bytes streamed
/// per slot, and the per-frame blend is bound by streaming the table), `u32` for vertex tables.
pub trait SlotIndex: Copy + Send + Sync + 'static {
    /// The largest number of targets this type can address.
    const MAX_TARGETS: usize;
    fn from_u32(i: u32) -> Self;
    fn at(self) -> usize;
}

impl SlotIndex for u16 {
    const MAX_TARGETS: usize = 1 << 16;
    fn from_u32(i: u32) -> Self {
        i as u16
    }
    #[inline(always)]
    fn at(self) -> usize {
        usize::from(self)
    }
}

impl SlotIndex for u32 {
    const MAX_TARGETS: usize = u32::MAX as usize;
    fn from_u32(i: u32) -> Self {
        i
    }
    #[inline(always)]
    fn at(self) -> usize {
        self as usize
    }
}

/// A rig's weight table ready for the per-frame loops.
#[derive(Debug, Clone, Default)]
pub struct WeightTable<I = u32> {
    pub k: usize,
    pub index: Vec<I>,
    pub weight: Vec<f32>,
    /// Slots that were unusable (out of range) in the rig's table, for the log.
    pub dropped_slots: usize,
    /// Whether some coefficient is negative (a linear-precision MLS rig): the renormalisation over
    /// tracked controllers then divides by at least [`MIN_SIGNED_RENORMALISER`].
    pub signed: bool,
}

impl<I: SlotIndex> WeightTable<I> {
    /// Sanitises `w` for `rows` rows whose indices must be `< targets` (`targets` must not exceed
    /// `I::MAX_TARGETS`; larger values are clamped, so out-of-range slots are dropped). `self_index`
    /// gives the index an unused slot points at (weight 0, so any in-range index would do; the row's own
    /// vertex keeps the smoothing gather local in memory).
    pub fn new(w: &VertexWeights, rows: usize, targets: usize, self_index: impl Fn(usize) -> u32) -> WeightTable<I> {
        let targets = targets.min(I::MAX_TARGETS);
        let k = w.k.max(1);
        let mut index = vec![I::from_u32(0); rows * k];
        let mut weight = vec![0.0f32; rows * k];
        let mut dropped_slots = 0;
        for row in 0..rows {
            let mut sum = 0.0f32;
            for slot in 0..k {
                let i = row * k + slot;
                let (c, wt) = (w.controller.get(i).copied(), w.weight.get(i).copied());
                index[i] = I::from_u32(self_index(row).min(targets.saturating_sub(1) as u32));
                match (c, wt) {
                    // Linear-precision (MLS) rigs have some negative coefficients (avatar::linear_precision).
                    (Some(c), Some(wt)) if (c as usize) < targets && wt.is_finite() && wt != 0.0 => {
                        index[i] = I::from_u32(c);
                        weight[i] = wt;
                        sum += wt;
                    }
                    (Some(c), _) if c != u32::MAX && c as usize >= targets => dropped_slots += 1,
                    (None, _) | (_, None) if w.k > 0 => dropped_slots += 1,
                    _ => {}
                }
            }
            let row_weights = &mut weight[row * k..row * k + k];
            if sum > 0.0 {
                row_weights.iter_mut().for_each(|x| *x /= sum);
            } else {
                // Coefficients that cancel out cannot be normalised: the row does not move.
                row_weights.fill(0.0);
            }
        }
        let signed = weight.iter().any(|&w| w < 0.0);
        WeightTable { k, index, weight, dropped_slots, signed }
    }

    pub fn rows(&self) -> usize {
        self.index.len() / self.k
    }
}

/// Packs the controllers for [`blend`]: entry c = (a_c·t_c, a_c) with a_c = 1 for tracked and 0 for
/// untracked controllers, zero-padded to the next power of two (see [`blend`] for why).
///
/// The fourth lane (Vec3A's padding lane, free in SIMD) carries a_c, so one 4-wide multiply-add per
/// slot accumulates both Σ w·a·t and Σ w·a: the renormalisation over the tracked controllers costs one
/// division per vertex instead of a second accumulator per slot. Measured (100 k vertices, 468
/// controllers, k = 10, best of 300): 1.05 ms with a separate accumulator and multiply for a_c, 0.78 ms packed.
pub fn pack_controllers(translations: &[Vec3A], active: &[f32], out: &mut Vec<Vec4>) {
    out.clear();
    out.extend(translations.iter().zip(active).map(|(&t, &a)| (t * a).extend(a)));
    out.resize(out.len().next_power_of_two(), Vec4::ZERO);
}

/// Σ over a row's slots of w·c[index], c[index] looked up through `get`, renormalised by its a lane.
///
/// `SIGNED` floors the divisor (see [`MIN_SIGNED_RENORMALISER`]); it is a const parameter so the
/// inverse-square path keeps the plain division: a runtime floor measured 0.86 against 0.77 ms
/// (100 k vertices, best of 1000).
#[inline(always)]
fn accumulate<I: SlotIndex, const SIGNED: bool>(idx: &[I], w: &[f32], get: impl Fn(usize) -> Vec4) -> Vec3A {
    // Two accumulators over alternate slots: one chain of dependent adds (≈ 4 cycles each) per slot was
    // the loop's bound, two halve its length (100 k vertices, 3000 frames: 5.25 → 3.85 s CPU time).
    let (mut even, mut odd) = (Vec4::ZERO, Vec4::ZERO);
    let (pairs, rest_idx) = (idx.chunks_exact(2), idx.chunks_exact(2).remainder());
    let (wpairs, rest_w) = (w.chunks_exact(2), w.chunks_exact(2).remainder());
    for (c, wt) in pairs.zip(wpairs) {
        even += get(c[0].at()) * wt[0];
        odd += get(c[1].at()) * wt[1];
    }
    for (&c, &wt) in rest_idx.iter().zip(rest_w) {
        even += get(c.at()) * wt;
    }
    let acc = even + odd;
    // acc.w = Σ w·a: 1 when every controller is tracked (the table is normalised), 0 when none is.
    if acc.w > 0.0 {
        let divisor = if SIGNED { acc.w.max(MIN_SIGNED_RENORMALISER) } else { acc.w };
        Vec3A::from(acc.truncate() / divisor)
    } else {
        Vec3A::ZERO
    }
}

/// In a table with negative (MLS) coefficients the renormalisation over tracked controllers divides by
/// at least this: dropping a vertex's positive coefficients could otherwise leave a tiny sum of
/// cancelling terms to divide by, so a vertex that lost more than half its weight is damped toward no
/// local motion instead of amplified. (The retargeter imputes untracked controllers on such rigs first,
/// `impute.rs`; this guards the ones with no tracked neighbour.) Inverse-square tables (all weights positive) renormalise over any
/// tracked share, a convex combination that cannot amplify: flooring them too damped the canonical
/// face's lips, whose own controllers (≈ 99 % of their weight) were untracked, 2.9 → 4.0 % jaw error.
pub const MIN_SIGNED_RENORMALISER: f32 = 0.5;

/// Runs `$row` (a closure-like body over `get`) with the fastest lookup into `$c`: for the usual
/// power-of-two lengths a fixed-size array with the index masked by N − 1, which proves every lookup in
/// range so the hot loop has no bounds check (and no `unsafe`); the masked index equals the slot's own
/// because tables only hold indices < K ≤ N. Other lengths use the checked slice.
macro_rules! with_lookup {
    ($c:expr, |$get:ident| $body:expr) => {{
        let c: &[Vec4] = $c;
        macro_rules! fixed {
            ($n:literal) => {
                match <&[Vec4; $n]>::try_from(c) {
                    Ok(a) => {
                        let $get = |i: usize| a[i & ($n - 1)];
                        $body
                    }
                    Err(_) => {
                        let $get = |i: usize| c[i];
                        $body
                    }
                }
            };
        }
        match c.len() {
            64 => fixed!(64),
            128 => fixed!(128),
            256 => fixed!(256),
            512 => fixed!(512),
            1024 => fixed!(1024),
            2048 => fixed!(2048),
            _ => {
                let $get = |i: usize| c[i];
                $body
            }
        }
    }};
}

/// δ_v = Σ w·a_c·t_c / Σ w·a_c over the vertex's controllers (`controllers` from [`pack_controllers`]),
/// i.e. the weights renormalised over the tracked ones (the divisor floored on signed tables); a vertex
/// with no tracked controller gets 0. Every table index must be < `controllers.len()` (a shorter array
/// panics).
pub fn blend<I: SlotIndex>(table: &WeightTable<I>, controllers: &[Vec4], out: &mut [Vec3A]) {
    if table.signed {
        blend_rows::<I, true>(table, controllers, out);
    } else {
        blend_rows::<I, false>(table, controllers, out);
    }
}

fn blend_rows<I: SlotIndex, const SIGNED: bool>(table: &WeightTable<I>, controllers: &[Vec4], out: &mut [Vec3A]) {
    let k = table.k;
    with_lookup!(controllers, |get| {
        let rows = table.index.chunks_exact(k).zip(table.weight.chunks_exact(k));
        out.iter_mut().zip(rows).for_each(|(o, (idx, w))| *o = accumulate::<I, SIGNED>(idx, w, get));
    })
}

/// The posed vertices `R·(rest + δ) + T` with δ from [`blend`], in one pass: no δ buffer is written and
/// read back (the per-frame path when smoothing is off). `out` is cleared and refilled.
///
/// Measured (100 k vertices, 468 controllers, k = 10, best of 300): 0.74 ms (0.80 ms with one
/// accumulator in `accumulate`, 1.0 ms with four in an array). A 4-byte slot with u16
/// quantised weights (half the bytes streamed) measured 1.0 ms — the loop is bound by instructions per
/// slot (the u16 → f32 conversion adds one), not by memory — so weights stay f32.
pub fn blend_pose<I: SlotIndex>(table: &WeightTable<I>, controllers: &[Vec4], rest: &[Vec3A], rigid: &RigidMotion, out: &mut Vec<Vec3>) {
    if table.signed {
        blend_pose_rows::<I, true>(table, controllers, rest, rigid, out);
    } else {
        blend_pose_rows::<I, false>(table, controllers, rest, rigid, out);
    }
}

fn blend_pose_rows<I: SlotIndex, const SIGNED: bool>(table: &WeightTable<I>, controllers: &[Vec4], rest: &[Vec3A], rigid: &RigidMotion, out: &mut Vec<Vec3>) {
    let k = table.k;
    let (m, t) = (Mat3A::from_quat(rigid.rotation), Vec3A::from(rigid.translation));
    out.clear();
    with_lookup!(controllers, |get| {
        let rows = rest.iter().zip(table.index.chunks_exact(k).zip(table.weight.chunks_exact(k)));
        out.extend(rows.map(|(&r, (idx, w))| Vec3::from(m * (r + accumulate::<I, SIGNED>(idx, w, get)) + t)));
    })
}

/// `R·(rest + δ) + T` per vertex into `out` (cleared and refilled).
pub fn pose(rest: &[Vec3A], delta: &[Vec3A], rigid: &RigidMotion, out: &mut Vec<Vec3>) {
    let (m, t) = (Mat3A::from_quat(rigid.rotation), Vec3A::from(rigid.translation));
    out.clear();
    out.extend(rest.iter().zip(delta).map(|(&r, &d)| Vec3::from(m * (r + d) + t)));
}

/// `passes` of δ ← λ·Σ_j w_ij δ_j + (1 − λ)·δ over the smoothing neighbours; `scratch` is the other
/// ping-pong buffer (same length), the result ends in `delta`.
pub fn smooth(table: &WeightTable<u32>, delta: &mut Vec<Vec3A>, scratch: &mut Vec<Vec3A>, passes: u32, lambda: f32) {
    let k = table.k;
    scratch.resize(delta.len(), Vec3A::ZERO);
    for _ in 0..passes {
        let rows = table.index.chunks_exact(k).zip(table.weight.chunks_exact(k));
        for ((o, &own), (idx, w)) in scratch.iter_mut().zip(delta.iter()).zip(rows) {
            let mut acc = Vec3A::ZERO;
            for (&j, &wt) in idx.iter().zip(w) {
                acc += delta[j as usize] * wt;
            }
            *o = acc * lambda + own * (1.0 - lambda);
        }
        std::mem::swap(delta, scratch);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(k: usize, controller: Vec<u32>, weight: Vec<f32>, rows: usize, targets: usize) -> WeightTable<u32> {
        WeightTable::new(&VertexWeights { k, controller, weight }, rows, targets, |r| r as u32)
    }

    #[test]
    fn blend_renormalises_over_tracked() {
        // Vertex 0: controllers 0 (0.5), 1 (0.3), unused; vertex 1: controller 2 only.
        let t = table(3, vec![0, 1, u32::MAX, 2, u32::MAX, u32::MAX], vec![0.5, 0.3, 0.0, 1.0, 0.0, 0.0], 2, 3);
        assert_eq!(t.dropped_slots, 0);
        assert!((t.weight[0] - 0.625).abs() < 1e-6); // renormalised 0.5/0.8
        let tr = [Vec3A::X, Vec3A::Y, Vec3A::Z];
        let mut out = [Vec3A::ZERO; 2];
        let mut packed = Vec::new();
        pack_controllers(&tr, &[1.0; 3], &mut packed);
        assert_eq!(packed.len(), 4);
        blend(&t, &packed, &mut out);
        assert!((out[0] - Vec3A::new(0.625, 0.375, 0.0)).length() < 1e-6);
        assert_eq!(out[1], Vec3A::Z);
        // Controller 1 untracked: vertex 0 follows controller 0 alone; vertex 1 loses its only one.
        pack_controllers(&tr, &[1.0, 0.0, 0.0], &mut packed);
        blend(&t, &packed, &mut out);
        assert!((out[0] - Vec3A::X).length() < 1e-6);
        assert_eq!(out[1], Vec3A::ZERO);
        // Vertex 0 with only controller 1 (0.375 of its weight) tracked follows it alone.
        pack_controllers(&tr, &[0.0, 1.0, 1.0], &mut packed);
        blend(&t, &packed, &mut out);
        assert!((out[0] - Vec3A::Y).length() < 1e-6, "{}", out[0]);
        // Signed (MLS) coefficients are kept; a row whose coefficients cancel is zeroed.
        let signed = table(3, vec![0, 1, 2, 0, 1, 2], vec![0.8, 0.4, -0.2, 0.5, -0.5, 0.0], 2, 3);
        assert_eq!(&signed.weight[0..3], &[0.8, 0.4, -0.2]);
        assert_eq!(&signed.weight[3..6], &[0.0, 0.0, 0.0]);
        assert!(signed.signed && !t.signed);
        pack_controllers(&tr, &[1.0; 3], &mut packed);
        blend(&signed, &packed, &mut out);
        assert!((out[0] - Vec3A::new(0.8, 0.4, -0.2)).length() < 1e-6);
        // Only controller 2 (−0.2) tracked: the sum is negative, the vertex does not move. Only 0 and 2
        // (0.6 of the weight): renormalised by 0.6. Only 1 (0.4 < 0.5): damped, (0.4·Y)/0.5.
        for (active, expected) in [([0.0, 0.0, 1.0], Vec3A::ZERO), ([1.0, 0.0, 1.0], Vec3A::new(0.8, 0.0, -0.2) / 0.6), ([0.0, 1.0, 0.0], Vec3A::Y * 0.8)] {
            pack_controllers(&tr, &active, &mut packed);
            blend(&signed, &packed, &mut out);
            assert!((out[0] - expected).length() < 1e-6, "{active:?}: {} vs {expected}", out[0]);
        }
        // Out-of-range slots are dropped, not trusted.
        let bad = table(1, vec![7], vec![1.0], 1, 3);
        assert_eq!((bad.dropped_slots, bad.weight[0]), (1, 0.0));
    }

    #[test]
    fn fused_pose_matches_blend_then_pose() {
        // 5 vertices, 3 controllers (one untracked), k = 2; rotation 0.5 rad about Z and a translation.
        let t = table(2, vec![0, 1, 1, 2, 2, 0, 0, u32::MAX, 2, 1], vec![0.7, 0.3, 0.5, 0.5, 0.9, 0.1, 1.0, 0.0, 0.6, 0.4], 5, 3);
        let tr = [Vec3A::new(1.0, 0.0, 0.5), Vec3A::new(-2.0, 1.0, 0.0), Vec3A::new(0.0, 3.0, -1.0)];
        let rest: Vec<Vec3A> = (0..5).map(|i| Vec3A::new(i as f32, 1.0 - i as f32, 0.5 * i as f32)).collect();
        let rigid = RigidMotion { rotation: glam::Quat::from_rotation_z(0.5), translation: Vec3::new(0.1, -0.2, 0.3) };
        let mut packed = Vec::new();
        pack_controllers(&tr, &[1.0, 0.0, 1.0], &mut packed);
        let mut delta = vec![Vec3A::ZERO; 5];
        blend(&t, &packed, &mut delta);
        // Vertex 1 has controllers 1 (untracked) and 2: it follows 2 alone; vertex 0: 0 alone.
        assert!((delta[1] - tr[2]).length() < 1e-6 && (delta[0] - tr[0]).length() < 1e-6);
        let (mut fused, mut split) = (Vec::new(), Vec::new());
        blend_pose(&t, &packed, &rest, &rigid, &mut fused);
        pose(&rest, &delta, &rigid, &mut split);
        for (i, (a, b)) in fused.iter().zip(&split).enumerate() {
            let by_hand = rigid.apply(Vec3::from(rest[i] + delta[i]));
            assert!((*a - *b).length() < 1e-6 && (*a - by_hand).length() < 1e-5, "vertex {i}: {a} {b} {by_hand}");
        }
    }

    #[test]
    fn smoothing_pass_by_hand() {
        // Path 0-1-2, each vertex averages itself and its neighbours equally.
        let t = table(3, vec![0, 1, u32::MAX, 1, 0, 2, 2, 1, u32::MAX], vec![0.5, 0.5, 0.0, 1.0, 1.0, 1.0, 0.5, 0.5, 0.0], 3, 3);
        let mut delta = vec![Vec3A::ZERO, Vec3A::splat(3.0), Vec3A::ZERO];
        let mut scratch = Vec::new();
        smooth(&t, &mut delta, &mut scratch, 1, 0.6);
        // v0: 0.6·1.5 + 0.4·0 = 0.9; v1: 0.6·1 + 0.4·3 = 1.8.
        assert!((delta[0].x - 0.9).abs() < 1e-6 && (delta[1].x - 1.8).abs() < 1e-6 && (delta[2].x - 0.9).abs() < 1e-6);
        // A constant field is a fixed point.
        let mut c = vec![Vec3A::ONE; 3];
        smooth(&t, &mut c, &mut scratch, 5, 0.6);
        assert!(c.iter().all(|v| (*v - Vec3A::ONE).length() < 1e-6));
    }
}
