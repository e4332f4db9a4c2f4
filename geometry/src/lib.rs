//! Triangle meshes and their I/O, pinhole cameras, a software RGBD renderer, Laplacians and heat-method
//! geodesics for vfad.

pub mod camera;
pub mod io;
pub mod mesh;
pub mod render;
pub mod shapes;
pub mod texture;
pub mod topology;
pub mod weld;
pub mod laplacian;
pub mod geodesic;

pub use camera::{Camera, FaceFraming};
pub use mesh::{Aabb, AvatarMesh, TriMesh};
pub use render::{render, render_into, RenderMesh, RenderOutput, RenderSettings};
pub use texture::Texture;
pub use topology::MeshReport;
pub use weld::WeldOptions;
