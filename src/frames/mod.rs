//! The typed values handed from one stage to the next (DESIGN.md, "the one picture"). Each stage takes
//! one of these and returns the next; no stage reaches back into another.

mod aligned;
mod animated;
mod mesh;

pub use aligned::{AlignedFrame, AlignedQuality, CropBox, DepthNormalization};
pub use animated::AnimatedFrame;
pub use mesh::{MeshFrame, MeshQuality};
