//! Pictures for people: colourised depth, overlays and PNG writing.

mod canvas;
mod colormap;
mod png_out;

pub use canvas::Canvas;
pub use colormap::{colorize_depth, DepthRange};
pub use png_out::{write_rgb_png, write_gray16_png};
