//! Pictures for people: colourised depth, overlays and PNG writing.

mod colormap;
mod png_out;

pub use colormap::{colorize_depth, DepthRange};
pub use png_out::{write_rgb_png, write_gray16_png};
