//! SSD anchors of MediaPipe's short-range face detector (BlazeFace, 128×128 input).
//!
//! The parameters are those of MediaPipe's `SsdAnchorsCalculator` options for this model: 4 layers with strides
//! 8, 16, 16, 16, one aspect ratio (1.0) plus one interpolated scale, anchor centres at cell centres, and
//! `fixed_anchor_size`, so every anchor has unit width and height and only its centre matters. Consecutive
//! layers with the same stride share one grid: 16×16×2 + 8×8×6 = 896 anchors, the regressor count of the graph.

use glam::Vec2;

/// Input side of the detector, in pixels.
pub const DETECTOR_INPUT_SIZE: usize = 128;
const STRIDES: [usize; 4] = [8, 16, 16, 16];
/// Each layer contributes one anchor for aspect ratio 1.0 and one for the interpolated scale.
const ANCHORS_PER_LAYER_PER_CELL: usize = 2;
const ANCHOR_OFFSET: f32 = 0.5;

/// Anchor centres in the detector input's unit square, in the order of the graph's 896 outputs.
pub fn face_detector_anchors() -> Vec<Vec2> {
    let mut anchors = Vec::with_capacity(896);
    let mut layer = 0;
    while layer < STRIDES.len() {
        let stride = STRIDES[layer];
        let mut per_cell = 0;
        while layer < STRIDES.len() && STRIDES[layer] == stride {
            per_cell += ANCHORS_PER_LAYER_PER_CELL;
            layer += 1;
        }
        let cells = DETECTOR_INPUT_SIZE.div_ceil(stride);
        for y in 0..cells {
            for x in 0..cells {
                let centre = Vec2::new(
                    (x as f32 + ANCHOR_OFFSET) / cells as f32,
                    (y as f32 + ANCHOR_OFFSET) / cells as f32,
                );
                anchors.extend(std::iter::repeat_n(centre, per_cell));
            }
        }
    }
    anchors
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn anchor_grid_matches_the_graph_layout() {
        let anchors = face_detector_anchors();
        assert_eq!(anchors.len(), 896);
        // First layer: 16×16 cells, two anchors each, row-major.
        assert_eq!(anchors[0], Vec2::new(0.5 / 16.0, 0.5 / 16.0));
        assert_eq!(anchors[1], anchors[0]);
        assert_eq!(anchors[2], Vec2::new(1.5 / 16.0, 0.5 / 16.0));
        assert_eq!(anchors[511], Vec2::new(15.5 / 16.0, 15.5 / 16.0));
        // Second grid: 8×8 cells, six anchors each.
        assert_eq!(anchors[512], Vec2::new(0.5 / 8.0, 0.5 / 8.0));
        assert_eq!(anchors[517], anchors[512]);
        assert_eq!(anchors[518], Vec2::new(1.5 / 8.0, 0.5 / 8.0));
        assert_eq!(anchors[895], Vec2::new(7.5 / 8.0, 7.5 / 8.0));
    }
}
