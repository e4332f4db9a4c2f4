use crate::inference::InferenceError;

#[derive(Debug, thiserror::Error)]
pub enum FaceError {
    #[error(transparent)]
    Inference(#[from] InferenceError),
    #[error("image has no pixels")]
    EmptyImage,
    #[error("face model output: {0}")]
    Model(String),
    #[error("depth for alignment: {0}")]
    Depth(String),
}
