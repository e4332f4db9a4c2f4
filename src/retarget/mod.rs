//! Mesh retarget (paper §3.2, network.md §2.3): from an animated frame's backward flow Φ and predicted
//! depth to a deformed avatar mesh. Controllers are tracked through Φ (`flow`), lifted to 3-D with the
//! predicted depth through P⁻¹ (`lift`; against the source render's exact surface when the retargeter
//! has it, `source_surface`), screened (`tracking`), filtered over time (`filter`), optionally
//! split into a global rigid head motion and a local residual (`rigid`), and blended per vertex with the
//! rig's geodesic weights (untracked controllers imputed from their neighbours first on MLS rigs, `impute`),
//! then smoothed (`blend`). [`Retargeter`] runs it per frame; `oracle` is the
//! proof: known deformations rendered, their true flow fed back, the error measured.

pub mod blend;
pub mod config;
pub mod filter;
pub mod flow;
pub mod impute;
pub mod lift;
pub mod oracle;
pub mod retargeter;
pub mod rigid;
pub mod source_surface;
pub mod synthetic;
pub mod tracking;

pub use config::{ConfigProblem, FlowInversionConfig, JumpConfig, OneEuroConfig, RetargetConfig};
pub use retargeter::Retargeter;
pub use rigid::RigidMotion;
pub use tracking::ControllerStatus;
