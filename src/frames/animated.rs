//! What the animation network produces per driving frame: the animated RGBD image of the avatar and the
//! dense backward flow that made it.

/// One animated frame at the model's resolution (square, `size`×`size`), row-major, top row first.
///
/// Conventions, shared by the network export and the retarget:
/// - `rgb` and `depth` are normalised to [−1, 1]; background depth is exactly −1. Depth maps back to
///   view depth with the rig's depth range: `view = near + (1 − d)/2 · (far − near)`, i.e. d = +1 at
///   `near`, d = −1 at `far` ("bigger = closer", so background −1 reads as infinitely far). The rig pads
///   its range around the avatar so the surface stays strictly inside (−1, 1).
/// - `flow_source_px[p]` is the **backward** flow Φ: the pixel position (x right, y down, pixel centres
///   at i + 0.5) in the *source* image (the avatar render) that output pixel p samples. The identity
///   flow is `(i + 0.5, j + 0.5)` at pixel (i, j). The network's grid_sample grid g ∈ [−1, 1]
///   (align_corners = false) converts as x = (g + 1)/2 · size.
#[derive(Debug, Clone, PartialEq)]
pub struct AnimatedFrame {
    pub frame_id: u64,
    pub size: u32,
    pub rgb: Vec<[f32; 3]>,
    pub depth: Vec<f32>,
    pub flow_source_px: Vec<[f32; 2]>,
    /// Device timestamp of the capture this frame animates.
    pub capture_timestamp_ns: u64,
}

impl AnimatedFrame {
    /// A frame whose flow is the identity and whose RGBD is background: the avatar at rest.
    pub fn identity(frame_id: u64, size: u32) -> AnimatedFrame {
        let n = size as usize * size as usize;
        let flow_source_px = (0..n)
            .map(|i| [(i % size as usize) as f32 + 0.5, (i / size as usize) as f32 + 0.5])
            .collect();
        AnimatedFrame { frame_id, size, rgb: vec![[-1.0; 3]; n], depth: vec![-1.0; n], flow_source_px, capture_timestamp_ns: 0 }
    }

    pub fn index(&self, x: u32, y: u32) -> usize {
        y as usize * self.size as usize + x as usize
    }
}
