//! The camera and image types shared by the renderers.

use crate::layout::GpuCamera;
use crate::scene::Camera;

/// The camera as the shaders take it, for a `width × height` film.
pub fn camera_to_gpu(camera: &Camera, width: u32, height: u32) -> GpuCamera {
    let m = camera.camera_to_world;
    let tan = (camera.yfov * 0.5).tan();
    let aspect = width as f32 / height as f32;
    let right = m.x_axis.truncate().normalize() * tan * aspect;
    let up = m.y_axis.truncate().normalize() * tan;
    let forward = -m.z_axis.truncate().normalize();
    let o = camera.position();
    GpuCamera {
        origin: [o.x, o.y, o.z, 0.0],
        right: right.extend(0.0).to_array(),
        up: up.extend(0.0).to_array(),
        forward: forward.extend(0.0).to_array(),
    }
}
