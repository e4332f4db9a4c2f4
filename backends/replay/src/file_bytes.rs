//! The bytes of a recording: memory-mapped from its file, so a take of many gigabytes replays without
//! being read into memory (the OS pages it in as playback reaches it), or owned (recordings built in
//! memory, tests, fuzzing).

use std::fs::File;
use std::ops::Deref;
use std::path::Path;

use vfa_backend::BackendError;

pub enum RecordingBytes {
    Mapped(memmap2::Mmap),
    Owned(Vec<u8>),
}

impl RecordingBytes {
    /// Maps a finished recording read-only. Replaying a file that another process is still writing or
    /// truncating is not supported (see the SAFETY note); vfad itself writes takes under a `.partial`
    /// name and renames them when complete, and k4arecorder files are complete when users have them.
    pub fn map(path: &Path) -> Result<RecordingBytes, BackendError> {
        let file = File::open(path).map_err(|e| BackendError::io(format!("{}: cannot open", path.display()), e))?;
        let len = file.metadata().map_err(|e| BackendError::io(format!("{}: cannot stat", path.display()), e))?.len();
        // An empty file cannot be mapped (EINVAL); the readers report it as empty.
        if len == 0 {
            return Ok(RecordingBytes::Owned(Vec::new()));
        }
        #[allow(unsafe_code)]
        // SAFETY: the map is read-only and private to this reader; the only hazard is another process
        // shrinking or rewriting the file while it is mapped, which the doc above rules out for the
        // recordings vfad replays. Every access goes through the `&[u8]` from `Deref`, with bounds checks.
        let map = unsafe { memmap2::Mmap::map(&file) }
            .map_err(|e| BackendError::io(format!("{}: cannot map", path.display()), e))?;
        // Playback reads front to back; let the kernel read ahead. Advice only, so a failure is harmless.
        let _ = map.advise(memmap2::Advice::Sequential);
        Ok(RecordingBytes::Mapped(map))
    }
}

impl Deref for RecordingBytes {
    type Target = [u8];

    fn deref(&self) -> &[u8] {
        match self {
            RecordingBytes::Mapped(map) => map,
            RecordingBytes::Owned(bytes) => bytes,
        }
    }
}

impl From<Vec<u8>> for RecordingBytes {
    fn from(bytes: Vec<u8>) -> Self {
        RecordingBytes::Owned(bytes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mapped_bytes_equal_the_file_and_empty_files_work() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("take.bin");
        let content: Vec<u8> = (0..10_000u32).map(|i| (i % 251) as u8).collect();
        std::fs::write(&path, &content).expect("write");
        let bytes = RecordingBytes::map(&path).expect("maps");
        assert!(matches!(bytes, RecordingBytes::Mapped(_)));
        assert_eq!(&bytes[..], &content[..]);
        let empty = dir.path().join("empty.bin");
        std::fs::write(&empty, b"").expect("write");
        assert!(RecordingBytes::map(&empty).expect("empty file opens").is_empty());
        let missing = RecordingBytes::map(&dir.path().join("missing.bin")).err().expect("missing file fails");
        assert!(missing.to_string().contains("missing.bin"), "{missing}");
    }
}
