//! The `synth` backend as the daemon's registry opens it: the head model of `actor/` as the actor source.

use vfa_backend::{Backend, BackendError, BackendOptions, ErrorKind};

use crate::actor::ActorModel;
use crate::backend::{ActorSource, SynthBackend};
use crate::canonical::load_canonical_face;
use crate::frame::Identity;
use crate::frame::{ActorFrame, Expression, HeadPose};

/// The file of the face-landmarker bundle that holds the canonical face (installed by scripts/setup-models).
pub const CANONICAL_FACE_FILE: &str = "geometry_pipeline_metadata_landmarks.binarypb";

impl ActorSource for ActorModel {
    fn frame(&mut self, expression: &Expression, pose: HeadPose) -> ActorFrame {
        self.pose(expression, pose)
    }
}

/// Opens the backend. It takes no input file: with one it is not this backend's (so `--backend auto` on a
/// recording never ends up here).
pub fn open_boxed(options: &BackendOptions) -> Result<Box<dyn Backend>, BackendError> {
    if let Some(input) = &options.input {
        return Err(BackendError::new(
            ErrorKind::NotMine,
            format!(
                "synth films its own actor and takes no input file (got {})",
                input.display()
            ),
        ));
    }
    let backend = SynthBackend::open_with(options, |config| {
        let path = config.models_dir.join(CANONICAL_FACE_FILE);
        let face = load_canonical_face(&path).map_err(|e| {
            BackendError::new(
                ErrorKind::InvalidArgument,
                format!("synth needs the canonical face from the face-landmarker bundle: {e} (run scripts/setup-models, or set models_dir=DIR)"),
            )
        })?;
        let identity = Identity::from_seed(config.identity_seed, false);
        Ok(Box::new(ActorModel::new(&face, &identity)) as Box<dyn ActorSource>)
    })?;
    Ok(Box::new(backend))
}
