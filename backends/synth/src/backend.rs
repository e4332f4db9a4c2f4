//! The `synth` backend: a seeded performance drives an actor, the Kinect simulation films it, and the
//! captures stream like a device's (paced to the device clock, or as fast as possible), optionally with
//! the ground truth written beside them.
//!
//! Settings (`key=value` in [`BackendOptions::settings`]):
//! - `seed` (u64, default 1): the performance, the room and the sensor noise;
//! - `identity` (u64, default = `seed`): which actor (passed to the actor factory);
//! - `frames` (u64, default unlimited): stream this many captures, then end;
//! - `fps` (5, 15 or 30; default 30): the device frame rate (period rounded to whole µs: 33,333 at 30);
//! - `speed` (`realtime` default: deliver each capture when the device clock says; `max`: as fast as
//!   possible);
//! - `models_dir` (where `geometry_pipeline_metadata_landmarks.binarypb` is; default `$VFAD_MODELS_DIR`,
//!   else `~/.cache/vfad/models`): for the actor factory;
//! - `ground_truth` (a directory, e.g. `take.gt`; default none): write the ground truth of every capture
//!   there (format: [`crate::ground_truth`]);
//! - `ir` (`true` default, or `false`): include the IR16 (active brightness) image.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use vfa_backend::{
    Backend, BackendError, BackendOptions, Calibration, Capture, DeviceInfo, ErrorKind,
    PixelFormat, StreamInfo, StreamKind,
};

use crate::frame::{ActorFrame, Expression, HeadPose};
use crate::ground_truth::GroundTruthWriter;
use crate::performance::Performance;
use crate::sensor::{synthetic_calibration, KinectSimulator, SensorOptions, SYNTHETIC_SERIAL};

/// Backend registry name.
pub const BACKEND_NAME: &str = "synth";
/// One-line description for the registry.
pub const BACKEND_DESCRIPTION: &str =
    "synthetic actor filmed by a simulated Azure Kinect (seeded, with ground truth)";
/// A landmark up to this far behind the rendered colour surface still counts as visible.
pub const VISIBILITY_TOLERANCE_M: f32 = 0.005;

/// Turns what the performance says into a posed actor. The real head model implements this; tests use
/// simple shapes.
pub trait ActorSource: Send {
    fn frame(&mut self, expression: &Expression, pose: HeadPose) -> ActorFrame;
}

/// How captures are paced.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SynthSpeed {
    /// Each capture is delivered when the device clock (started at `start`) reaches its timestamp.
    Realtime,
    /// As fast as they can be rendered.
    Max,
}

/// The `synth` backend's settings, checked before anything is built.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthConfig {
    pub seed: u64,
    pub identity_seed: u64,
    pub frames: Option<u64>,
    pub fps: u32,
    pub speed: SynthSpeed,
    pub models_dir: PathBuf,
    pub ground_truth: Option<PathBuf>,
    /// Whether captures carry the IR16 image (off for small fixture takes).
    pub ir: bool,
}

fn invalid(message: String) -> BackendError {
    BackendError::new(ErrorKind::InvalidArgument, message)
}

fn parse_u64(options: &BackendOptions, key: &str) -> Result<Option<u64>, BackendError> {
    options
        .setting(key)
        .map(|text| {
            text.trim().parse::<u64>().map_err(|_| {
                invalid(format!(
                    "synth setting `{key}={text}`: expected a non-negative integer"
                ))
            })
        })
        .transpose()
}

impl SynthConfig {
    pub fn from_options(options: &BackendOptions) -> Result<SynthConfig, BackendError> {
        const KNOWN: [&str; 8] = [
            "seed",
            "identity",
            "frames",
            "fps",
            "speed",
            "models_dir",
            "ground_truth",
            "ir",
        ];
        if let Some(key) = options
            .settings
            .keys()
            .find(|k| !KNOWN.contains(&k.as_str()))
        {
            return Err(invalid(format!(
                "synth setting `{key}` is unknown; known settings: {}",
                KNOWN.join(", ")
            )));
        }
        let seed = parse_u64(options, "seed")?.unwrap_or(1);
        let identity_seed = parse_u64(options, "identity")?.unwrap_or(seed);
        let frames = parse_u64(options, "frames")?;
        let fps = match parse_u64(options, "fps")? {
            None => 30,
            Some(f @ (5 | 15 | 30)) => f as u32,
            Some(other) => {
                return Err(invalid(format!(
                    "synth setting `fps={other}`: the Azure Kinect runs at 5, 15 or 30"
                )))
            }
        };
        let speed = match options.setting("speed") {
            None | Some("realtime") => SynthSpeed::Realtime,
            Some("max") => SynthSpeed::Max,
            Some(other) => {
                return Err(invalid(format!(
                    "synth setting `speed={other}`: expected `realtime` or `max`"
                )))
            }
        };
        let models_dir = match options.setting("models_dir") {
            Some(dir) => PathBuf::from(dir),
            None => default_models_dir()?,
        };
        let ground_truth = options.setting("ground_truth").map(PathBuf::from);
        let ir = match options.setting("ir") {
            None | Some("true" | "on" | "1") => true,
            Some("false" | "off" | "0") => false,
            Some(other) => {
                return Err(invalid(format!(
                    "synth setting `ir={other}`: expected true or false"
                )))
            }
        };
        Ok(SynthConfig {
            ir,
            seed,
            identity_seed,
            frames,
            fps,
            speed,
            models_dir,
            ground_truth,
        })
    }

    /// The device frame period, whole microseconds (33,333 at 30 fps).
    pub fn frame_period_us(&self) -> u64 {
        (1_000_000 + u64::from(self.fps) / 2) / u64::from(self.fps.max(1))
    }
}

/// `$VFAD_MODELS_DIR`, else `$HOME/.cache/vfad/models`.
pub fn default_models_dir() -> Result<PathBuf, BackendError> {
    if let Some(dir) = std::env::var_os("VFAD_MODELS_DIR") {
        return Ok(PathBuf::from(dir));
    }
    std::env::var_os("HOME")
        .map(|home| PathBuf::from(home).join(".cache/vfad/models"))
        .ok_or_else(|| {
            invalid(
                "synth: neither VFAD_MODELS_DIR nor HOME is set; pass models_dir=DIR".to_owned(),
            )
        })
}

/// The synthetic camera.
pub struct SynthBackend {
    config: SynthConfig,
    info: DeviceInfo,
    calibration: Calibration,
    performance: Performance,
    actor: Box<dyn ActorSource>,
    simulator: KinectSimulator,
    ground_truth: Option<GroundTruthWriter>,
    started_at: Option<Instant>,
    next_index: u64,
}

impl std::fmt::Debug for SynthBackend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SynthBackend")
            .field("config", &self.config)
            .field("next_index", &self.next_index)
            .finish()
    }
}

impl SynthBackend {
    pub fn new(
        config: SynthConfig,
        actor: Box<dyn ActorSource>,
    ) -> Result<SynthBackend, BackendError> {
        let calibration = synthetic_calibration();
        let options = SensorOptions {
            frame_period_us: config.frame_period_us(),
            with_ir: config.ir,
            ..SensorOptions::default()
        };
        let simulator = KinectSimulator::with_options(calibration.clone(), config.seed, options)
            .map_err(|e| {
                BackendError::with_source(
                    ErrorKind::Unsupported,
                    "synth: cannot build the sensor simulation",
                    e,
                )
            })?;
        let info = device_info(&config);
        Ok(SynthBackend {
            performance: Performance::from_seed(config.seed),
            config,
            info,
            calibration,
            actor,
            simulator,
            ground_truth: None,
            started_at: None,
            next_index: 0,
        })
    }

    /// Opens from registry options with an actor built by `make_actor` from the parsed settings (the
    /// registry's `open` for `synth` is this with the real head model).
    pub fn open_with(
        options: &BackendOptions,
        make_actor: impl FnOnce(&SynthConfig) -> Result<Box<dyn ActorSource>, BackendError>,
    ) -> Result<SynthBackend, BackendError> {
        let config = SynthConfig::from_options(options)?;
        let actor = make_actor(&config)?;
        SynthBackend::new(config, actor)
    }

    pub fn config(&self) -> &SynthConfig {
        &self.config
    }

    pub fn simulator(&self) -> &KinectSimulator {
        &self.simulator
    }

    fn render(&mut self, index: u64) -> Result<Capture, BackendError> {
        let t = index as f64 * self.config.frame_period_us() as f64 * 1e-6;
        let (expression, pose) = self.performance.at(t);
        let frame = self.actor.frame(&expression, pose);
        let capture = self.simulator.capture(&frame, index).map_err(|e| {
            BackendError::with_source(ErrorKind::BadData, format!("synth frame {index}"), e)
        })?;
        if let Some(writer) = &mut self.ground_truth {
            let landmarks: Vec<_> = frame
                .landmarks
                .iter()
                .map(|&p| frame.to_camera(p))
                .collect();
            let visible = self
                .simulator
                .color_visibility(&landmarks, VISIBILITY_TOLERANCE_M);
            writer
                .write_frame(
                    index,
                    self.simulator.device_timestamp_ns(index),
                    &frame,
                    &visible,
                )
                .map_err(|e| {
                    BackendError::with_source(
                        ErrorKind::Io,
                        format!("synth ground truth of frame {index}"),
                        e,
                    )
                })?;
        }
        Ok(capture)
    }
}

fn device_info(config: &SynthConfig) -> DeviceInfo {
    let fps = f64::from(config.fps);
    let stream = |kind, format, width, height| StreamInfo {
        kind,
        format: Some(format),
        width,
        height,
        fps,
    };
    let mut properties = BTreeMap::new();
    for (k, v) in [
        ("depth_mode", "NFOV_UNBINNED".to_owned()),
        ("color_mode", "MJPG_720P".to_owned()),
        ("wired_sync_mode", "STANDALONE".to_owned()),
        ("seed", config.seed.to_string()),
        ("identity", config.identity_seed.to_string()),
        (
            "frames",
            config
                .frames
                .map_or_else(|| "unlimited".to_owned(), |n| n.to_string()),
        ),
    ] {
        properties.insert(k.to_owned(), v);
    }
    DeviceInfo {
        backend: BACKEND_NAME.to_owned(),
        name: format!(
            "Synthetic Azure Kinect (seed {}, identity {})",
            config.seed, config.identity_seed
        ),
        serial: SYNTHETIC_SERIAL.to_owned(),
        firmware: BTreeMap::from([("synth".to_owned(), env!("CARGO_PKG_VERSION").to_owned())]),
        streams: [
            Some(stream(StreamKind::Color, PixelFormat::Mjpeg, 1280, 720)),
            Some(stream(StreamKind::Depth, PixelFormat::Depth16, 640, 576)),
            config
                .ir
                .then(|| stream(StreamKind::Ir, PixelFormat::Ir16, 640, 576)),
        ]
        .into_iter()
        .flatten()
        .collect(),
        properties,
    }
}

impl Backend for SynthBackend {
    fn info(&self) -> &DeviceInfo {
        &self.info
    }

    fn calibration(&self) -> &Calibration {
        &self.calibration
    }

    fn start(&mut self) -> Result<(), BackendError> {
        if self.started_at.is_some() {
            return Err(invalid("synth already started".to_owned()));
        }
        if let Some(dir) = &self.config.ground_truth {
            let writer = GroundTruthWriter::create(dir, &self.calibration)
                .map_err(|e| BackendError::with_source(ErrorKind::Io, "synth ground truth", e))?;
            self.ground_truth = Some(writer);
        }
        self.next_index = 0;
        self.started_at = Some(Instant::now());
        Ok(())
    }

    fn next_capture(&mut self, timeout: Duration) -> Result<Option<Capture>, BackendError> {
        let Some(started_at) = self.started_at else {
            return Err(invalid("synth: next_capture before start".to_owned()));
        };
        let index = self.next_index;
        if self.config.frames.is_some_and(|n| index >= n) {
            return Ok(None);
        }
        let due =
            started_at + Duration::from_micros(index.saturating_mul(self.config.frame_period_us()));
        if self.config.speed == SynthSpeed::Realtime {
            let wait = due.saturating_duration_since(Instant::now());
            if wait > timeout {
                std::thread::sleep(timeout);
                return Err(BackendError::new(
                    ErrorKind::Timeout,
                    format!("synth frame {index} is not due yet"),
                ));
            }
        }
        let capture = self.render(index)?;
        self.next_index += 1;
        if self.config.speed == SynthSpeed::Realtime {
            std::thread::sleep(due.saturating_duration_since(Instant::now()));
        }
        Ok(Some(capture))
    }

    fn stop(&mut self) -> Result<(), BackendError> {
        self.started_at = None;
        if let Some(writer) = self.ground_truth.take() {
            writer
                .finish()
                .map_err(|e| BackendError::with_source(ErrorKind::Io, "synth ground truth", e))?;
        }
        Ok(())
    }
}
