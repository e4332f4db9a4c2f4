//! Command-line interface: the arguments of every `vfad` command, parsed and checked before anything is
//! opened (phase 1 of the two-phase start).

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

/// The default take replayed by a bare `vfad --backend replay`, relative to the working directory (the
/// repository root in the README's quick start) — see `fixtures/README.md`.
pub const DEFAULT_TAKE: &str = "fixtures/takes/default.mcap";

#[derive(Debug, Parser)]
#[command(name = "vfad", version, about = "Versatile Face Animator capture daemon: RGBD face video in, deformed avatar meshes out")]
#[command(args_conflicts_with_subcommands = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    #[command(flatten)]
    pub run: RunArgs,
    /// More log output (-v info, -vv debug); RUST_LOG overrides.
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    pub verbose: u8,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the pipeline (the default when no command is given).
    Run(RunArgs),
    /// Show what a recording or calibration file holds.
    Inspect(InspectArgs),
    /// Record any backend into a native MCAP take.
    Record(RecordArgs),
    /// Write PNGs of colour, colourised depth and depth registered onto colour, for a person to look at.
    ExportFrames(ExportFramesArgs),
    /// Turn an RGBD image sequence from any camera into an MCAP take the replay backend plays.
    ImportFrames(ImportFramesArgs),
    /// List the capture backends compiled into this binary.
    Devices,
    /// Time the hot paths and compare them with a reference.
    Bench(BenchArgs),
    /// Bake an avatar's rig (controllers, weights, smoothing neighbours) into a rig file.
    Bake(BakeArgs),
    /// Render an avatar's source image: colour and depth side by side, controllers as dots.
    Snapshot(SnapshotArgs),
    /// Find the face in still images (PNG/JPEG): box, score, 478 landmarks and 52 blendshape scores.
    Landmarks(LandmarksArgs),
    /// Find an avatar's controllers: the face landmarker on its source render, landmarks bound to vertices.
    Controllers(ControllersArgs),
    /// Generate training data: synthetic actors filmed by the simulated Kinect, through the face front-end.
    #[cfg(feature = "synth")]
    SynthDataset(SynthDatasetArgs),
}

#[derive(Debug, Args)]
pub struct SynthDatasetArgs {
    /// Number of synthetic identities (actors).
    #[arg(long)]
    pub identities: u64,
    /// Clips (seeded performances) per identity.
    #[arg(long)]
    pub clips: u64,
    /// Output directory (created; an existing non-empty one needs --force).
    #[arg(long)]
    pub out: PathBuf,
    /// Frames per clip.
    #[arg(long, default_value_t = 48)]
    pub frames_per_clip: u64,
    /// Side of the aligned crop in pixels (the network's input size).
    #[arg(long, default_value_t = 256)]
    pub size: u32,
    /// Dataset seed: every identity and performance seed is derived from it.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Identities held out of training (the first K; default max(1, identities/5)).
    #[arg(long)]
    pub held_out: Option<u64>,
    /// Device frame rate (5, 15 or 30, as the Azure Kinect).
    #[arg(long, default_value_t = 30)]
    pub fps: u32,
    /// Write into an existing non-empty --out (files of the same names are replaced).
    #[arg(long)]
    pub force: bool,
    #[command(flatten)]
    pub inference: InferenceArgs,
}

#[derive(Debug, Args)]
pub struct ControllersArgs {
    /// The avatar mesh (.obj, .gltf or .glb).
    #[arg(long)]
    pub avatar: PathBuf,
    /// Render size of the source image (square).
    #[arg(long, default_value_t = 256)]
    pub size: u32,
    /// The controller file to write (docs/controllers.md), for `vfad bake --controllers`.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write the render with kept (green) and rejected (red) landmarks.
    #[arg(long)]
    pub overlay: Option<PathBuf>,
    /// Print the report as JSON (every rejected landmark with its reason).
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub inference: InferenceArgs,
}

/// Where the inference runtime and models are and how they run (every command that runs a model).
#[derive(Debug, Clone, Args)]
pub struct InferenceArgs {
    /// Models directory (default: $VFAD_MODELS_DIR, else $XDG_CACHE_HOME/vfad/models or ~/.cache/vfad/models,
    /// where scripts/setup-models installs).
    #[arg(long)]
    pub models_dir: Option<PathBuf>,
    /// The ONNX Runtime library (libonnxruntime.so) or its directory (default: ORT_DYLIB_PATH, else the
    /// models directory).
    #[arg(long)]
    pub ort_library: Option<PathBuf>,
    /// `cpu`, `cuda[:N]` or `tensorrt[:N]` (GPU providers need an ONNX Runtime built with them).
    #[arg(long, default_value = "cpu")]
    pub execution_provider: String,
    /// Threads ONNX Runtime may use inside one model run.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
}

#[derive(Debug, Args)]
pub struct LandmarksArgs {
    /// Images to look at (PNG or JPEG).
    #[arg(required = true)]
    pub images: Vec<PathBuf>,
    /// One JSON object per image (JSON Lines) instead of text.
    #[arg(long)]
    pub json: bool,
    /// Write `<name>.landmarks.png` overlays into this directory (created).
    #[arg(long)]
    pub overlay: Option<PathBuf>,
    #[command(flatten)]
    pub inference: InferenceArgs,
}

/// Which backend to open and how.
#[derive(Debug, Clone, Args)]
pub struct SourceArgs {
    /// Capture backend: see `vfad devices`.
    #[arg(long, default_value = "replay")]
    pub backend: String,
    /// Recording to play (replay backend).
    #[arg(long)]
    pub input: Option<PathBuf>,
    /// Replay pacing: `realtime`, `max`, or a factor like `2x`.
    #[arg(long)]
    pub speed: Option<String>,
    /// Start the recording again at its end.
    #[arg(long = "loop")]
    pub looping: bool,
    /// Backend-specific `key=value` settings.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub settings: Vec<String>,
}

#[derive(Debug, Clone, Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub source: SourceArgs,
    /// Stop after this many captures.
    #[arg(long)]
    pub frames: Option<u64>,
    /// Print one JSON object per capture and a JSON summary instead of text.
    #[arg(long)]
    pub json: bool,
    /// The face front-end: `auto` runs it when the models are installed (and says so when not), `on`
    /// fails without them, `off` skips it.
    #[arg(long, default_value = "auto", value_parser = ["auto", "on", "off"])]
    pub face: String,
    #[command(flatten)]
    pub inference: InferenceArgs,
}

#[derive(Debug, Args)]
pub struct InspectArgs {
    /// A recording (.mcap or k4arecorder .mkv).
    #[arg(required_unless_present = "calibration", conflicts_with = "calibration")]
    pub file: Option<PathBuf>,
    /// An Azure Kinect factory calibration JSON instead of a recording.
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Depth mode to derive the intrinsics for (default: the recording's, or NFOV_UNBINNED).
    #[arg(long)]
    pub depth_mode: Option<String>,
    /// Colour resolution to derive the intrinsics for (default: the recording's, or 720P).
    #[arg(long)]
    pub color_resolution: Option<String>,
    /// Print JSON (schema: docs/inspect-json.md).
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct RecordArgs {
    #[command(flatten)]
    pub source: SourceArgs,
    /// The MCAP file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Stop after this many captures.
    #[arg(long)]
    pub frames: Option<u64>,
    /// zstd level of the chunks: 1 keeps up with a live camera; up to 19 for smaller offline takes.
    #[arg(long, default_value_t = vfa_replay::mcap::DEFAULT_ZSTD_LEVEL)]
    pub zstd_level: u32,
}

#[derive(Debug, Args)]
pub struct ExportFramesArgs {
    /// A recording (.mcap or .mkv).
    pub file: PathBuf,
    /// Output directory (created).
    #[arg(long)]
    pub out: PathBuf,
    /// Capture index range `a..b` (end exclusive), `a..` or a single index.
    #[arg(long)]
    pub frames: Option<String>,
    /// Also run the face front-end and write each frame's aligned crop, normalised depth and landmarks.
    #[arg(long)]
    pub aligned: bool,
    /// Side of the aligned crop in pixels (the network's input size).
    #[arg(long, default_value_t = 256)]
    pub size: u32,
    #[command(flatten)]
    pub inference: InferenceArgs,
}

#[derive(Debug, Args)]
pub struct ImportFramesArgs {
    /// Glob of colour images (PNG or JPEG), sorted by name, e.g. 'take/*.jpg'.
    #[arg(long)]
    pub color: String,
    /// Glob of 16-bit (or 8-bit) greyscale depth PNGs, sorted by name, one per colour image.
    #[arg(long)]
    pub depth: String,
    /// Millimetres per depth unit (RealSense: 1.0 at the default 1 mm scale; phones often 0.1 or 1.0).
    #[arg(long)]
    pub depth_scale: f64,
    /// Colour intrinsics `fx,fy,cx,cy` in pixels.
    #[arg(long)]
    pub intrinsics: String,
    /// Depth intrinsics `fx,fy,cx,cy` when depth is not aligned to colour (default: aligned).
    #[arg(long)]
    pub depth_intrinsics: Option<String>,
    /// Colour-from-depth translation `x,y,z` in millimetres when depth has its own camera (default 0).
    #[arg(long, allow_hyphen_values = true)]
    pub depth_to_color_mm: Option<String>,
    /// Frames per second of the sequence.
    #[arg(long)]
    pub fps: f64,
    /// The MCAP file to write.
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// What to time: `decode`, `retarget` (per-frame retarget time on 10 k / 100 k-vertex synthetic
    /// rigs and the oracle error table on the canonical face), `bake` (468 controllers on 10 k /
    /// 100 k-vertex meshes beside potpourri3d) or `face` (detection, landmarks, blendshapes and alignment
    /// per frame, beside onnxruntime-python on the same graphs and inputs).
    #[arg(default_value = "decode")]
    pub what: String,
    /// Iterations per measurement.
    #[arg(long, default_value_t = 50)]
    pub iterations: u32,
    /// Runtime and models for `face` (also `--threads`, the intra-op threads of each model run).
    #[command(flatten)]
    pub inference: InferenceArgs,
}

#[derive(Debug, Args)]
pub struct BakeArgs {
    /// The avatar mesh (.obj, .gltf or .glb).
    #[arg(long)]
    pub avatar: PathBuf,
    /// Controller file (docs/controllers.md); default: the identity map on the MediaPipe canonical face.
    #[arg(long)]
    pub controllers: Option<PathBuf>,
    /// Distance the controller weights are built on.
    #[arg(long, default_value = "geodesic", value_parser = ["geodesic", "euclidean"])]
    pub metric: String,
    /// How vertices blend their controllers' motion: moving least squares over the inverse-square weights
    /// (reproduces linear fields, gives way to the weights at surface gaps such as the mouth), or the
    /// paper's inverse-square weights themselves. docs/retarget.md compares them.
    #[arg(long, default_value = "linear-mls", value_parser = ["linear-mls", "inverse-square"])]
    pub interpolation: String,
    /// Gradient ridge of --interpolation linear-mls (scale-free; larger is closer to inverse-square).
    #[arg(long, value_name = "RIDGE")]
    pub mls_ridge: Option<f32>,
    /// Render size of the source image (square).
    #[arg(long, default_value_t = 256)]
    pub size: u32,
    /// The rig file to write (JSON); with --emit-controllers, the controller file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Rig cache directory (default: $VFAD_RIG_CACHE_DIR, $XDG_CACHE_HOME/vfad/rigs or ~/.cache/vfad/rigs).
    #[arg(long)]
    pub cache_dir: Option<PathBuf>,
    /// Bake even when the cache holds this rig, and do not store it there.
    #[arg(long)]
    pub no_cache: bool,
    /// Instead of baking, sample COUNT controllers (farthest-point over the camera-facing vertices) and
    /// write them as a controller file to --out.
    #[arg(long, value_name = "COUNT", conflicts_with = "controllers")]
    pub emit_controllers: Option<usize>,
}

#[derive(Debug, Args)]
pub struct SnapshotArgs {
    /// The avatar mesh (.obj, .gltf or .glb).
    #[arg(long)]
    pub avatar: PathBuf,
    /// Controller file to draw; default: the identity map on the canonical face, else none.
    #[arg(long)]
    pub controllers: Option<PathBuf>,
    /// The PNG to write (2·size × size).
    #[arg(long)]
    pub out: PathBuf,
    /// Render size of each half (square).
    #[arg(long, default_value_t = 512)]
    pub size: u32,
}
