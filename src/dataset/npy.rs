//! A streaming writer of NumPy `.npy` files (format version 1.0) holding little-endian float16 arrays in C
//! order, the layout `numpy.load` reads without options.
//!
//! Layout: the magic `\x93NUMPY`, version bytes 1 0, a u16 little-endian header length, then the header — a
//! Python dict literal `{'descr': '<f2', 'fortran_order': False, 'shape': (…), }` padded with spaces and ended
//! by `\n` so that the data starts at a multiple of 64 bytes — then the elements.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::half::extend_f16_le;
use super::DatasetError;

/// `\x93NUMPY` and format version 1.0.
pub const NPY_MAGIC_V1: [u8; 8] = [0x93, b'N', b'U', b'M', b'P', b'Y', 1, 0];
/// The data of a version 1.0 file starts at a multiple of this.
pub const NPY_ALIGNMENT: usize = 64;

/// The complete preamble (magic, version, length, padded header dict) of a C-order `<f2` array of `shape`.
pub fn npy_f16_preamble(shape: &[usize]) -> Result<Vec<u8>, DatasetError> {
    let dims = match shape {
        [one] => format!("({one},)"),
        _ => format!("({})", shape.iter().map(usize::to_string).collect::<Vec<_>>().join(", ")),
    };
    let mut dict = format!("{{'descr': '<f2', 'fortran_order': False, 'shape': {dims}, }}");
    // Pad with spaces so that magic + version + length + dict + '\n' is a multiple of 64.
    let unpadded = NPY_MAGIC_V1.len() + 2 + dict.len() + 1;
    let padding = (NPY_ALIGNMENT - unpadded % NPY_ALIGNMENT) % NPY_ALIGNMENT;
    dict.extend(std::iter::repeat_n(' ', padding));
    dict.push('\n');
    let length = u16::try_from(dict.len()).map_err(|_| DatasetError::Format {
        what: "npy header".into(),
        problem: format!("{} bytes for shape {shape:?}; version 1.0 allows 65535", dict.len()),
    })?;
    let mut out = Vec::with_capacity(NPY_MAGIC_V1.len() + 2 + dict.len());
    out.extend_from_slice(&NPY_MAGIC_V1);
    out.extend_from_slice(&length.to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    Ok(out)
}

/// Writes one float16 array element by element (f32 in, rounded to nearest even), checking at the end that
/// exactly `shape`'s element count was written.
pub struct NpyF16Writer {
    path: PathBuf,
    out: BufWriter<File>,
    shape: Vec<usize>,
    expected: usize,
    written: usize,
    scratch: Vec<u8>,
}

impl std::fmt::Debug for NpyF16Writer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NpyF16Writer").field("path", &self.path).field("shape", &self.shape).field("written", &self.written).finish()
    }
}

impl NpyF16Writer {
    pub fn create(path: &Path, shape: &[usize]) -> Result<NpyF16Writer, DatasetError> {
        let expected = shape.iter().try_fold(1usize, |n, &d| n.checked_mul(d)).ok_or_else(|| DatasetError::Format {
            what: path.display().to_string(),
            problem: format!("shape {shape:?} has more elements than memory can address"),
        })?;
        let preamble = npy_f16_preamble(shape)?;
        let file = File::create(path).map_err(DatasetError::io(path))?;
        let mut out = BufWriter::with_capacity(1 << 20, file);
        out.write_all(&preamble).map_err(DatasetError::io(path))?;
        Ok(NpyF16Writer { path: path.to_path_buf(), out, shape: shape.to_vec(), expected, written: 0, scratch: Vec::new() })
    }

    /// Appends the next `values.len()` elements (C order).
    pub fn write(&mut self, values: &[f32]) -> Result<(), DatasetError> {
        if self.written + values.len() > self.expected {
            return Err(DatasetError::Format {
                what: self.path.display().to_string(),
                problem: format!("{} more elements after {} would pass the {} of shape {:?}", values.len(), self.written, self.expected, self.shape),
            });
        }
        self.scratch.clear();
        extend_f16_le(&mut self.scratch, values);
        self.out.write_all(&self.scratch).map_err(DatasetError::io(&self.path))?;
        self.written += values.len();
        Ok(())
    }

    /// Flushes; an array that is not complete is an error (the file would not load).
    pub fn finish(mut self) -> Result<u64, DatasetError> {
        if self.written != self.expected {
            return Err(DatasetError::Format {
                what: self.path.display().to_string(),
                problem: format!("{} elements written, shape {:?} needs {}", self.written, self.shape, self.expected),
            });
        }
        self.out.flush().map_err(DatasetError::io(&self.path))?;
        Ok((npy_f16_preamble(&self.shape)?.len() + 2 * self.expected) as u64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn preamble_is_numpy_v1_and_64_aligned() {
        let p = npy_f16_preamble(&[3, 4, 64, 64]).unwrap();
        assert_eq!(p.len(), 128);
        assert_eq!(&p[..8], b"\x93NUMPY\x01\x00");
        assert_eq!(u16::from_le_bytes([p[8], p[9]]) as usize, p.len() - 10);
        let text = std::str::from_utf8(&p[10..]).unwrap();
        assert!(text.starts_with("{'descr': '<f2', 'fortran_order': False, 'shape': (3, 4, 64, 64), }"));
        assert!(text.ends_with(" \n"));
        assert!(npy_f16_preamble(&[5]).unwrap()[10..].starts_with(b"{'descr': '<f2', 'fortran_order': False, 'shape': (5,), }"));
        for shape in [vec![1usize], vec![48, 4, 256, 256], vec![100_000, 4, 1024, 1024]] {
            assert_eq!(npy_f16_preamble(&shape).unwrap().len() % 64, 0, "{shape:?}");
        }
    }

    #[test]
    fn writer_writes_halves_and_checks_the_count() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.npy");
        let mut w = NpyF16Writer::create(&path, &[2, 2]).unwrap();
        w.write(&[1.0, -1.0]).unwrap();
        w.write(&[0.5, 65504.0]).unwrap();
        assert!(w.write(&[0.0]).is_err());
        assert_eq!(w.finish().unwrap(), 128 + 8, "a 60-byte dict pads the preamble to 128");
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(bytes.len(), 136);
        assert_eq!(&bytes[128..], &[0x00, 0x3c, 0x00, 0xbc, 0x00, 0x38, 0xff, 0x7b]);

        let short = NpyF16Writer::create(&dir.path().join("b.npy"), &[3]).unwrap();
        assert!(short.finish().unwrap_err().to_string().contains("0 elements written, shape [3] needs 3"));
    }
}
