//! f32 → IEEE 754 binary16 ("half", numpy's `<f2`), rounded to nearest, ties to even — by hand, so the
//! dataset writer needs no extra crate.

/// The binary16 bit pattern nearest to `x` (ties to the even pattern). Values beyond the largest half
/// (65504) round to ±infinity as IEEE prescribes (from 65520 up); NaN stays a quiet NaN of the same sign.
pub fn f32_to_f16_bits(x: f32) -> u16 {
    let bits = x.to_bits();
    let sign = ((bits >> 16) & 0x8000) as u16;
    let exponent = ((bits >> 23) & 0xff) as i32;
    let mantissa = bits & 0x007f_ffff;
    if exponent == 0xff {
        // Infinity keeps its sign; a NaN keeps its top payload bits and is made quiet (never infinity).
        return if mantissa == 0 { sign | 0x7c00 } else { sign | 0x7e00 | (mantissa >> 13) as u16 };
    }
    // The binary16 biased exponent of the same power of two.
    let e = exponent - 127 + 15;
    if e >= 0x1f {
        return sign | 0x7c00;
    }
    if e <= 0 {
        // Subnormal half (units of 2^-24), or zero. x = m·2^(e−38) with the implicit bit in m, i.e.
        // m·2^(e−14) units: shift right by 14 − e. Below e = −10 the value is under half a unit.
        if e < -10 {
            return sign;
        }
        let m = mantissa | 0x0080_0000;
        let shift = (14 - e) as u32;
        let q = m >> shift;
        let rest = m & ((1 << shift) - 1);
        let half = 1 << (shift - 1);
        let q = if rest > half || (rest == half && q & 1 == 1) { q + 1 } else { q };
        // q may reach 0x400, which is exactly the smallest normal's pattern.
        return sign | q as u16;
    }
    let q = ((e as u32) << 10) | (mantissa >> 13);
    let rest = mantissa & 0x1fff;
    // A carry out of the mantissa steps the exponent, and out of the largest exponent gives infinity:
    // both are what the bit pattern does by itself.
    let q = if rest > 0x1000 || (rest == 0x1000 && q & 1 == 1) { q + 1 } else { q };
    sign | q as u16
}

/// Appends the little-endian halves of `values` to `out`.
pub fn extend_f16_le(out: &mut Vec<u8>, values: &[f32]) {
    out.reserve(values.len() * 2);
    for &v in values {
        out.extend_from_slice(&f32_to_f16_bits(v).to_le_bytes());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Independent decoder: the value a binary16 pattern denotes, from the definition.
    fn f16_value(h: u16) -> f64 {
        let sign = if h & 0x8000 != 0 { -1.0 } else { 1.0 };
        let exponent = i32::from((h >> 10) & 0x1f);
        let mantissa = f64::from(h & 0x3ff);
        match exponent {
            0 => sign * mantissa * 2f64.powi(-24),
            0x1f if mantissa == 0.0 => sign * f64::INFINITY,
            0x1f => f64::NAN,
            _ => sign * (1.0 + mantissa / 1024.0) * 2f64.powi(exponent - 15),
        }
    }

    #[test]
    fn known_values() {
        // Patterns from the IEEE 754 binary16 tables (e.g. numpy.float16(x).view(np.uint16)).
        let cases: [(f32, u16); 16] = [
            (0.0, 0x0000),
            (-0.0, 0x8000),
            (1.0, 0x3c00),
            (-1.0, 0xbc00),
            (0.5, 0x3800),
            (-2.0, 0xc000),
            (0.1, 0x2e66),
            (1.0 / 3.0, 0x3555),
            (65504.0, 0x7bff),
            (65519.0, 0x7bff),
            (65520.0, 0x7c00),
            (1e6, 0x7c00),
            (f32::INFINITY, 0x7c00),
            (f32::NEG_INFINITY, 0xfc00),
            (5.960_464_5e-8, 0x0001), // 2^-24, the smallest subnormal
            (6.103_515_6e-5, 0x0400), // 2^-14, the smallest normal
        ];
        for (x, want) in cases {
            assert_eq!(f32_to_f16_bits(x), want, "{x}");
        }
        assert_eq!(f32_to_f16_bits(2f32.powi(-25)), 0x0000, "half a unit ties to even (0)");
        assert_eq!(f32_to_f16_bits(1.5 * 2f32.powi(-25)), 0x0001);
        assert_eq!(f32_to_f16_bits(3.0 * 2f32.powi(-25)), 0x0002, "1.5 units ties to even (2)");
        assert_eq!(f32_to_f16_bits(1.0 + 2f32.powi(-11)), 0x3c00, "tie below an even mantissa");
        assert_eq!(f32_to_f16_bits(1.0 + 3.0 * 2f32.powi(-11)), 0x3c02, "tie above an odd mantissa");
        let nan = f32_to_f16_bits(f32::NAN);
        assert!(nan & 0x7c00 == 0x7c00 && nan & 0x03ff != 0);
    }

    #[test]
    fn every_half_round_trips_and_midpoints_tie_to_even() {
        for h in 0u16..=0xffff {
            let v = f16_value(h);
            if v.is_nan() {
                continue;
            }
            assert_eq!(f32_to_f16_bits(v as f32), h, "pattern {h:#06x} = {v}");
            // The midpoint to the next pattern away from zero (within the finite range).
            let next = h.wrapping_add(1);
            let w = f16_value(next);
            if (next & 0x7fff) >= 0x7c00 || w.is_nan() {
                continue;
            }
            let mid = (v + w) / 2.0; // exact in f32: halves have 11 significant bits
            let even = if h & 1 == 0 { h } else { next };
            assert_eq!(f32_to_f16_bits(mid as f32), even, "midpoint of {h:#06x} and {next:#06x}");
            let nudge = (w - v).abs() / 64.0;
            let toward_w = if w > v { mid + nudge } else { mid - nudge };
            let toward_v = if w > v { mid - nudge } else { mid + nudge };
            assert_eq!(f32_to_f16_bits(toward_w as f32), next);
            assert_eq!(f32_to_f16_bits(toward_v as f32), h);
        }
    }
}
