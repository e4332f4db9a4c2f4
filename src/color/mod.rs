//! Colour decoding: every colour pixel format a backend delivers (MJPEG, NV12, YUY2, BGRA, RGB8) becomes
//! tightly packed 8-bit RGB.

mod decode;

pub use decode::{ColorDecoder, DecodeError, RgbImage};
