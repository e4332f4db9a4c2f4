//! Renders the synthetic actor frontally with vfa-geometry's rasteriser: neutral, jaw open, smile, blink,
//! turned head, for three identities. Writes `<out>/<identity>_<case>.png` and, beside each, the ground-
//! truth landmarks projected with the same camera (`.truth.json`: 478 [x, y] pixels).
//!
//! cargo run -p vfa-synth --release --example actor_snapshot -- [OUT_DIR] [CANONICAL.binarypb]

use std::path::PathBuf;

use glam::{Affine3A, Mat3, Mat4, Vec2, Vec3};
use vfa_geometry::camera::Camera;
use vfa_geometry::render::{render, RenderMesh, RenderSettings};
use vfa_geometry::texture::Texture;
use vfa_synth::actor::ActorModel;
use vfa_synth::canonical::load_canonical_face;
use vfa_synth::identity::linear_to_srgb;
use vfa_synth::{Expression, HeadPose, Identity};

const WIDTH: u32 = 640;
const HEIGHT: u32 = 480;
const FOCAL_PX: f32 = 600.0;
const DISTANCE_M: f32 = 0.55;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = PathBuf::from(args.next().unwrap_or_else(|| "/tmp/actor_snapshot".into()));
    let canonical = args.next().map(PathBuf::from).unwrap_or_else(|| {
        let home = std::env::var_os("HOME").unwrap_or_default();
        PathBuf::from(home).join(".cache/vfad/models/geometry_pipeline_metadata_landmarks.binarypb")
    });
    std::fs::create_dir_all(&out)?;
    let face = load_canonical_face(&canonical)?;
    let identities = [
        ("neutral", Identity::neutral()),
        ("seed3", Identity::from_seed(3, false)),
        ("seed11", Identity::from_seed(11, false)),
    ];
    let cases: [(&str, Expression, f32); 6] = [
        ("neutral", Expression::default(), 0.0),
        (
            "jaw_open",
            Expression {
                jaw_open: 0.8,
                ..Default::default()
            },
            0.0,
        ),
        (
            "smile",
            Expression {
                smile: 1.0,
                ..Default::default()
            },
            0.0,
        ),
        (
            "blink",
            Expression {
                blink_left: 1.0,
                blink_right: 1.0,
                ..Default::default()
            },
            0.0,
        ),
        (
            "turned",
            Expression {
                gaze: Vec2::new(0.2, 0.05),
                ..Default::default()
            },
            0.5,
        ),
        (
            "mixed",
            Expression {
                jaw_open: 0.4,
                pucker: 0.6,
                brow_raise: 1.0,
                ..Default::default()
            },
            -0.25,
        ),
    ];
    // OpenCV camera; the renderer's camera is OpenGL-style, so flip y and z (pixel = fx·x/z + cx, cy + fy·y/z).
    let gl_from_cv = Mat4::from_scale(Vec3::new(1.0, -1.0, -1.0));
    let camera = Camera::from_intrinsics(
        FOCAL_PX,
        FOCAL_PX,
        WIDTH as f32 / 2.0,
        HEIGHT as f32 / 2.0,
        WIDTH,
        HEIGHT,
        0.05,
        5.0,
        gl_from_cv,
    )?;
    for (name, identity) in &identities {
        let model = ActorModel::new(&face, identity);
        for (case, expression, yaw) in &cases {
            let rotation =
                Mat3::from_rotation_x(std::f32::consts::PI) * Mat3::from_rotation_y(*yaw);
            let pose = HeadPose {
                camera_from_head: Affine3A::from_mat3_translation(
                    rotation,
                    Vec3::new(0.0, 0.01, DISTANCE_M),
                ),
            };
            let frame = model.pose(expression, pose);
            let positions: Vec<Vec3> = frame
                .positions
                .iter()
                .map(|&p| frame.to_camera(p))
                .collect();
            let normals = model.vertex_normals(&positions);
            let size = frame.texture_size;
            let rgb: Vec<[u8; 3]> = frame
                .texture
                .iter()
                .map(|c| c.map(|x| (linear_to_srgb(x) * 255.0).round() as u8))
                .collect();
            let texture = Texture::new(size, size, rgb)?;
            let mesh = RenderMesh {
                positions: &positions,
                normals: &normals,
                uvs: &frame.uvs,
                colors: &[],
                triangles: &frame.triangles,
                texture: Some(&texture),
            };
            let settings = RenderSettings {
                ambient: 0.45,
                light_in_camera: Vec3::new(0.2, 0.3, 1.0).normalize(),
                background: [118, 124, 130],
                ..RenderSettings::default()
            };
            let image = render(&mesh, &camera, &settings)?;
            let png = out.join(format!("{name}_{case}.png"));
            image.write_color_png(&png)?;
            let truth: Vec<[f32; 2]> = frame
                .landmarks
                .iter()
                .map(|&l| {
                    let c = frame.to_camera(l);
                    [
                        FOCAL_PX * c.x / c.z + WIDTH as f32 / 2.0,
                        FOCAL_PX * c.y / c.z + HEIGHT as f32 / 2.0,
                    ]
                })
                .collect();
            std::fs::write(
                out.join(format!("{name}_{case}.truth.json")),
                serde_json::to_string(&truth)?,
            )?;
            println!("{}", png.display());
        }
    }
    Ok(())
}
