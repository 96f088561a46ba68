//! Blender Cycles as `bench-throughput`'s production anchor: the same glTF, image size, samples
//! and path length rendered by Cycles on the CPU (its light tree, as many threads as the twin),
//! timed in the same run rather than quoted. Cycles comes from PyPI (`pip install bpy`, a Python
//! 3.11 module); the renderer never needs it.

use std::path::Path;
use std::process::Command;

use anyhow::{bail, Context, Result};

/// Imports the glTF, sets Cycles up as `render` is set up (box filter of one pixel, no
/// denoising, no adaptive sampling, no clamping, no caustics, a black world; `max_depth` − 1
/// bounces, as pbrt's depth counts the first vertex too), renders without writing a file and
/// prints one line: `CYCLES <import s> <render s>`. The render's time includes Cycles' scene
/// set-up (BVH, light tree), as a user waits for it.
const SCRIPT: &str = r#"
import sys, time
import bpy
path, w, h, spp, bounces, threads = sys.argv[1], *map(int, sys.argv[2:7])
t0 = time.perf_counter()
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=path)
t1 = time.perf_counter()
sc = bpy.context.scene
cameras = [o for o in sc.objects if o.type == 'CAMERA']
if cameras:
    sc.camera = cameras[0]
c = sc.cycles
sc.render.engine = 'CYCLES'
c.device = 'CPU'
sc.render.threads_mode = 'FIXED'
sc.render.threads = threads
sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = w, h, 100
c.samples = spp
c.use_adaptive_sampling = False
c.use_denoising = False
c.max_bounces = c.diffuse_bounces = c.glossy_bounces = bounces
c.transmission_bounces = c.transparent_max_bounces = 0
c.caustics_reflective = c.caustics_refractive = False
c.sample_clamp_direct = c.sample_clamp_indirect = 0
c.pixel_filter_type = 'BOX'
c.filter_width = 1.0
c.use_light_tree = True
sc.world = bpy.data.worlds.new('black')
sc.world.color = (0, 0, 0)
t2 = time.perf_counter()
bpy.ops.render.render()
t3 = time.perf_counter()
print(f'CYCLES {t1 - t0:.6f} {t3 - t2:.6f}')
"#;

/// One Cycles render of `gltf`: seconds of the render call (set-up included, import excluded).
pub fn render_seconds(
    python: &Path,
    gltf: &Path,
    width: u32,
    height: u32,
    spp: u32,
    max_depth: u32,
    threads: usize,
) -> Result<f64> {
    let bounces = max_depth.saturating_sub(1);
    let output = Command::new(python)
        .arg("-c")
        .arg(SCRIPT)
        .arg(gltf)
        .args([width, height, spp, bounces].map(|v| v.to_string()))
        .arg(threads.to_string())
        .output()
        .with_context(|| format!("--cycles: could not run {}", python.display()))?;
    let stdout = String::from_utf8_lossy(&output.stdout);
    let line = stdout.lines().find_map(|l| l.strip_prefix("CYCLES "));
    let Some(line) = line.filter(|_| output.status.success()) else {
        let stderr = String::from_utf8_lossy(&output.stderr);
        let hint = if stderr.contains("No module named 'bpy'") {
            " (Blender's Python module: `pip install bpy==5.0.1` for Python 3.11)"
        } else {
            ""
        };
        let tail: Vec<&str> = stderr.lines().rev().take(6).collect();
        bail!(
            "--cycles: {} did not render {}{hint}: {}",
            python.display(),
            gltf.display(),
            tail.into_iter().rev().collect::<Vec<_>>().join("\n")
        );
    };
    let seconds: Vec<f64> = line.split_whitespace().filter_map(|v| v.parse().ok()).collect();
    match seconds[..] {
        [_, render] if render > 0.0 => Ok(render),
        _ => bail!("--cycles: unreadable timing line `{line}`"),
    }
}
