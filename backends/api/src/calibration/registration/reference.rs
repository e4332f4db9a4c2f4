//! The original registration rasteriser, kept unchanged as the reference the fast path in the parent
//! module is checked against (tests) and timed against (`benches/registration.rs`, through
//! [`DepthToColor::register_reference`]). It projects with the f64 `Projector` and
//! rasterises each triangle with its own bounding box, exactly as before the fast path existed.

use super::{pixel_span, DepthToColor, EDGE_TOLERANCE, MAX_TRIANGLE_SPAN_PX, SKIP_INTERPOLATION_RATIO};

/// A depth pixel seen from the colour camera: where it lands and its colour-frame z.
#[derive(Debug, Clone, Copy)]
struct Vertex {
    u: f32,
    v: f32,
    z_mm: f32,
    valid: bool,
}

impl Vertex {
    const INVALID: Vertex = Vertex { u: 0.0, v: 0.0, z_mm: 0.0, valid: false };
}

/// Register `depth_mm` (already size-checked) into `out` (colour-sized, zeroed).
pub(super) fn rasterise(reg: &DepthToColor, depth_mm: &[u16], out: &mut [u16]) {
    let width = reg.rays.width as usize;
    let mut rows = vec![Vertex::INVALID; 2 * width];
    let (mut prev, mut cur) = rows.split_at_mut(width);
    for (x, slot) in prev.iter_mut().enumerate() {
        *slot = vertex(reg, x, depth_mm.get(x).copied().unwrap_or(0));
    }
    for y in 1..reg.rays.height as usize {
        let row_start = y * width;
        for x in 0..width {
            let i = row_start + x;
            cur[x] = vertex(reg, i, depth_mm.get(i).copied().unwrap_or(0));
            if x > 0 {
                draw_quad(reg, [prev[x - 1], prev[x], cur[x], cur[x - 1]], out);
            }
        }
        std::mem::swap(&mut prev, &mut cur);
    }
}

fn vertex(reg: &DepthToColor, index: usize, depth_mm: u16) -> Vertex {
    let Some(point) = reg.rays.point(index, depth_mm) else { return Vertex::INVALID };
    let in_color = reg.color_from_depth.apply(point);
    match reg.color_projector.project(in_color) {
        Some([u, v]) => Vertex { u, v, z_mm: in_color[2], valid: true },
        None => Vertex::INVALID,
    }
}

/// Corners in the order top-left, top-right, bottom-right, bottom-left. All four valid: two triangles
/// split along TL–BR; one invalid: the triangle of the other three; more: nothing.
fn draw_quad(reg: &DepthToColor, corners: [Vertex; 4], out: &mut [u16]) {
    let valid_count = corners.iter().filter(|c| c.valid).count();
    if valid_count < 3 {
        return;
    }
    let (z_min, z_max) = corners
        .iter()
        .filter(|c| c.valid)
        .fold((f32::MAX, f32::MIN), |(lo, hi), c| (lo.min(c.z_mm), hi.max(c.z_mm)));
    if z_max - z_min > SKIP_INTERPOLATION_RATIO * z_min {
        return;
    }
    let [tl, tr, br, bl] = corners;
    if valid_count == 4 {
        draw_triangle(reg, [tl, tr, br], out);
        draw_triangle(reg, [tl, br, bl], out);
    } else {
        let mut three = [Vertex::INVALID; 3];
        for (slot, c) in three.iter_mut().zip(corners.iter().filter(|c| c.valid)) {
            *slot = *c;
        }
        draw_triangle(reg, three, out);
    }
}

/// Fill the colour pixels whose centres lie inside the triangle (edges inclusive) with the screen-space
/// linear interpolation of z, keeping the nearer value where one is already set.
fn draw_triangle(reg: &DepthToColor, [a, b, c]: [Vertex; 3], out: &mut [u16]) {
    let (u_min, u_max) = (a.u.min(b.u).min(c.u), a.u.max(b.u).max(c.u));
    let (v_min, v_max) = (a.v.min(b.v).min(c.v), a.v.max(b.v).max(c.v));
    if u_max - u_min > MAX_TRIANGLE_SPAN_PX || v_max - v_min > MAX_TRIANGLE_SPAN_PX {
        return;
    }
    let (x0, x1) = pixel_span(u_min - EDGE_TOLERANCE, u_max + EDGE_TOLERANCE, reg.color.width);
    let (y0, y1) = pixel_span(v_min - EDGE_TOLERANCE, v_max + EDGE_TOLERANCE, reg.color.height);
    if x0 >= x1 || y0 >= y1 {
        return;
    }
    let area = edge(a, b, c.u, c.v);
    if area.abs() < 1e-12 {
        return;
    }
    let inv_area = 1.0 / area;
    let stride = reg.color.width as usize;
    for y in y0..y1 {
        let py = y as f32;
        for x in x0..x1 {
            let px = x as f32;
            let wa = edge(b, c, px, py) * inv_area;
            let wb = edge(c, a, px, py) * inv_area;
            let wc = edge(a, b, px, py) * inv_area;
            if wa < -EDGE_TOLERANCE || wb < -EDGE_TOLERANCE || wc < -EDGE_TOLERANCE {
                continue;
            }
            let z = wa * a.z_mm + wb * b.z_mm + wc * c.z_mm;
            let z_mm = (z + 0.5) as u16;
            if let Some(slot) = out.get_mut(y * stride + x) {
                if *slot == 0 || (z_mm != 0 && z_mm < *slot) {
                    *slot = z_mm;
                }
            }
        }
    }
}

/// Twice the signed area of (p, q, (x, y)).
#[inline]
fn edge(p: Vertex, q: Vertex, x: f32, y: f32) -> f32 {
    (q.u - p.u) * (y - p.v) - (q.v - p.v) * (x - p.u)
}
