//! The replay backend: a recording reader plus pacing and looping, behind the `Backend` trait.

use std::fs::File;
use std::io::Read;
use std::path::Path;
use std::time::{Duration, Instant};

use vfa_backend::{Backend, BackendError, BackendOptions, Calibration, Capture, DeviceInfo, ErrorKind};

use crate::config::ReplayConfig;
use crate::mcap::McapReader;
use crate::mkv::MkvReader;
use crate::pacing::Pacer;
use crate::source::RecordingReader;

/// Which container a recording is, from its first bytes (not its extension).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RecordingFormat {
    Mcap,
    /// Matroska, as k4arecorder writes it.
    Mkv,
}

const MCAP_MAGIC: &[u8] = b"\x89MCAP0\r\n";
const EBML_MAGIC: &[u8] = &[0x1A, 0x45, 0xDF, 0xA3];

impl RecordingFormat {
    pub fn sniff(path: &Path) -> Result<RecordingFormat, BackendError> {
        let mut head = [0u8; 8];
        let mut file = File::open(path).map_err(|e| BackendError::io(format!("{}", path.display()), e))?;
        let n = read_up_to(&mut file, &mut head).map_err(|e| BackendError::io(format!("{}", path.display()), e))?;
        let head = &head[..n];
        if head.starts_with(MCAP_MAGIC) {
            Ok(RecordingFormat::Mcap)
        } else if head.starts_with(EBML_MAGIC) {
            Ok(RecordingFormat::Mkv)
        } else {
            Err(BackendError::new(
                ErrorKind::NotMine,
                format!(
                    "{}: not a recording: expected MCAP magic 89 4D 43 41 50 30 or Matroska/EBML magic 1A 45 DF A3 at byte 0, found {}",
                    path.display(),
                    hex(head)
                ),
            ))
        }
    }
}

fn read_up_to(file: &mut File, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match file.read(&mut buf[n..])? {
            0 => break,
            k => n += k,
        }
    }
    Ok(n)
}

fn hex(bytes: &[u8]) -> String {
    if bytes.is_empty() {
        return "an empty file".to_string();
    }
    bytes.iter().map(|b| format!("{b:02X}")).collect::<Vec<_>>().join(" ")
}

/// Opens a recording with the reader its first bytes call for.
pub fn open_recording(path: &Path) -> Result<Box<dyn RecordingReader>, BackendError> {
    Ok(match RecordingFormat::sniff(path)? {
        RecordingFormat::Mcap => Box::new(McapReader::open(path)?),
        RecordingFormat::Mkv => Box::new(MkvReader::open(path)?),
    })
}

/// Plays a recording as if it were a camera.
pub struct ReplayBackend {
    reader: Box<dyn RecordingReader>,
    config: ReplayConfig,
    pacer: Pacer,
    /// A capture read but not yet due (its pacing delay was longer than the caller's timeout).
    pending: Option<Capture>,
    started: bool,
    loops_completed: u64,
}

impl ReplayBackend {
    pub fn open(config: ReplayConfig) -> Result<ReplayBackend, BackendError> {
        let reader = open_recording(&config.input)?;
        Ok(ReplayBackend { reader, pacer: Pacer::new(config.speed), config, pending: None, started: false, loops_completed: 0 })
    }

    /// The registry's `open` for the name `replay`.
    pub fn open_boxed(options: &BackendOptions) -> Result<Box<dyn Backend>, BackendError> {
        Ok(Box::new(ReplayBackend::open(ReplayConfig::from_options(options)?)?))
    }

    pub fn capture_count(&self) -> Option<u64> {
        self.reader.capture_count()
    }

    /// How many times a looping replay has wrapped around.
    pub fn loops_completed(&self) -> u64 {
        self.loops_completed
    }

    fn read_next(&mut self) -> Result<Option<Capture>, BackendError> {
        if let Some(capture) = self.reader.next_capture()? {
            return Ok(Some(capture));
        }
        if !self.config.looping {
            return Ok(None);
        }
        self.reader.rewind()?;
        self.pacer.restart();
        self.loops_completed += 1;
        // A recording with no captures at all would loop forever without yielding.
        match self.reader.next_capture()? {
            Some(capture) => Ok(Some(capture)),
            None => Err(BackendError::bad_data(format!("{}: recording has no captures to loop", self.config.input.display()))),
        }
    }
}

impl Backend for ReplayBackend {
    fn info(&self) -> &DeviceInfo {
        self.reader.info()
    }

    fn calibration(&self) -> &Calibration {
        self.reader.calibration()
    }

    fn start(&mut self) -> Result<(), BackendError> {
        if self.started {
            return Err(BackendError::new(ErrorKind::InvalidArgument, "replay already started"));
        }
        self.started = true;
        self.pacer.restart();
        Ok(())
    }

    fn next_capture(&mut self, timeout: Duration) -> Result<Option<Capture>, BackendError> {
        if !self.started {
            return Err(BackendError::new(ErrorKind::InvalidArgument, "next_capture before start"));
        }
        let capture = match self.pending.take() {
            Some(capture) => capture,
            None => match self.read_next()? {
                Some(capture) => capture,
                None => return Ok(None),
            },
        };
        let device_ns = capture.device_timestamp_ns().unwrap_or(0);
        let delay = self.pacer.delay_for(device_ns, Instant::now());
        if delay > timeout {
            std::thread::sleep(timeout);
            self.pending = Some(capture);
            return Err(BackendError::new(ErrorKind::Timeout, "next recorded capture is not due yet"));
        }
        std::thread::sleep(delay);
        Ok(Some(capture))
    }

    fn stop(&mut self) -> Result<(), BackendError> {
        self.started = false;
        self.pending = None;
        Ok(())
    }
}
