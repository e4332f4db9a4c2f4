//! The actor's head: MediaPipe's canonical face (vertex i = landmark i for i < 468) shaped by an
//! [`Identity`](crate::Identity), closed into a head (skull, neck, ears), with eyeballs that follow the
//! gaze, lids that blink, a jaw that opens onto a dark mouth cavity with teeth, and a procedural albedo.
//!
//! - `loops.rs`: the landmark loops (face oval, lids, lips, brows) the rig and the painter use.
//! - `field.rs`: smooth weight functions, value noise and 2-D polygon distances.
//! - `shape.rs`: identity deformations of the canonical face.
//! - `parts.rs`: the head mesh: which vertex is computed how (the [`parts::VertexRule`]s) and the UV atlas.
//! - `rig.rs`: expression displacements, blink and jaw weights.
//! - `albedo.rs`: the procedural texture.
//! - `model.rs`: [`ActorModel`], which poses all of it into an [`ActorFrame`](crate::ActorFrame).
//!
//! The head surface (face, skull, mouth cavity, eye sockets) is closed once coincident seam vertices are
//! welded by position; eyeballs, ears and neck are separate closed meshes that the head encloses or
//! overlaps.

pub mod albedo;
pub mod field;
pub mod loops;
pub mod model;
pub mod parts;
pub mod rig;
pub mod shape;

pub use model::{ActorModel, DEFAULT_TEXTURE_SIZE};
