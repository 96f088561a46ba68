//! glTF loading and the built-in scene generator.
//!
//! `SHADOWGUIDE_UPDATE_SCENES=1 cargo test --test gltf` (or `shadowguide scene NAME --out
//! scenes/NAME.gltf`) rewrites the committed scenes from their generators.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use glam::{Mat3, Mat4, Quat, Vec3};
use serde_json::Value;
use shadowguide::scene::builtin;
use shadowguide::scene::gltf_writer::{
    GltfBuilder, LightDesc, LightKind, MaterialDesc, MeshData, NodeDesc, PrimitiveDesc, SamplerDesc, Topology,
};
use shadowguide::scene::{load_gltf, load_gltf_slice, PunctualKind, Scene, SceneError, Wrap};

// ---------------------------------------------------------------------------------------
// Helpers

/// A fresh directory under the system temp dir, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> Self {
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!("shadowguide-gltf-{tag}-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }

    fn write(&self, name: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
        let path = self.0.join(name);
        std::fs::write(&path, bytes).unwrap();
        path
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn v(x: f32, y: f32, z: f32) -> Vec3 {
    Vec3::new(x, y, z)
}

/// The unit right triangle in the xy plane, normal +z.
fn unit_triangle() -> MeshData {
    MeshData {
        positions: vec![[0., 0., 0.], [1., 0., 0.], [0., 1., 0.]],
        normals: vec![[0., 0., 1.]; 3],
        uvs: vec![],
        indices: Some(vec![0, 1, 2]),
    }
}

/// A builder holding one node with the unit triangle, so the scene is never empty.
fn builder_with_triangle() -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let mesh = b.add_simple_mesh("tri", &unit_triangle(), None);
    b.add_node(&NodeDesc { mesh: Some(mesh), ..NodeDesc::new("tri node") });
    b
}

fn load_text(text: &str) -> Result<Scene, SceneError> {
    load_gltf_slice(text.as_bytes(), None)
}

/// Edits a generated glTF document as JSON.
fn patch(text: &str, edit: impl FnOnce(&mut Value)) -> String {
    let mut doc: Value = serde_json::from_str(text).unwrap();
    edit(&mut doc);
    serde_json::to_string(&doc).unwrap()
}

fn geometric_normal(scene: &Scene, t: usize) -> Vec3 {
    let [a, b, c] = scene.triangle_positions(t);
    (b - a).cross(c - a).normalize()
}

fn assert_close(a: Vec3, b: Vec3, eps: f32, what: &str) {
    assert!((a - b).abs().max_element() <= eps, "{what}: {a} != {b}");
}

fn manifest_path(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

// ---------------------------------------------------------------------------------------
// The generator and the committed Cornell box

#[test]
fn committed_scenes_match_their_generators() {
    for name in builtin::NAMES {
        let generated = builtin::generate(name).unwrap();
        assert_eq!(generated, builtin::generate(name).unwrap(), "{name}: generator is not deterministic");
        let path = manifest_path(&format!("scenes/{name}.gltf"));
        if std::env::var_os("SHADOWGUIDE_UPDATE_SCENES").is_some() {
            std::fs::write(&path, &generated).unwrap();
        }
        let committed = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(
            committed == generated,
            "{} differs from generate(\"{name}\"); rerun with SHADOWGUIDE_UPDATE_SCENES=1",
            path.display()
        );
    }
    assert_eq!(builtin::generate("no such scene"), None);
}

#[test]
fn cornell_is_valid_gltf() {
    let text = builtin::generate("cornell").unwrap();
    let doc: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(doc["asset"]["version"], "2.0");
    assert!(doc.get("extensionsRequired").is_none());
    let used = doc["extensionsUsed"].as_array().unwrap();
    assert!(used.contains(&Value::from("KHR_materials_emissive_strength")));

    let uri = doc["buffers"][0]["uri"].as_str().unwrap();
    let payload = uri.strip_prefix("data:application/octet-stream;base64,").unwrap();
    use base64::Engine as _;
    let bin = base64::engine::general_purpose::STANDARD.decode(payload).unwrap();
    assert_eq!(doc["buffers"][0]["byteLength"].as_u64().unwrap() as usize, bin.len());
    assert_eq!(bin.len() % 4, 0);

    for view in doc["bufferViews"].as_array().unwrap() {
        let (offset, len) = (view["byteOffset"].as_u64().unwrap(), view["byteLength"].as_u64().unwrap());
        assert_eq!(offset % 4, 0, "unaligned view {view}");
        assert!(offset + len <= bin.len() as u64);
        let target = view["target"].as_u64().unwrap();
        assert!(target == 34962 || target == 34963);
    }
    for mesh in doc["meshes"].as_array().unwrap() {
        for prim in mesh["primitives"].as_array().unwrap() {
            let accessor = &doc["accessors"][prim["attributes"]["POSITION"].as_u64().unwrap() as usize];
            assert_eq!(accessor["min"].as_array().unwrap().len(), 3);
            assert_eq!(accessor["max"].as_array().unwrap().len(), 3);
        }
    }
    let light = doc["materials"].as_array().unwrap().iter().find(|m| m["name"] == "light").unwrap();
    assert_eq!(light["extensions"]["KHR_materials_emissive_strength"]["emissiveStrength"], 17.0);
    assert_eq!(light["pbrMetallicRoughness"]["baseColorFactor"], serde_json::json!([0.0, 0.0, 0.0, 1.0]));
}

#[test]
fn cornell_loads() {
    let scene = load_gltf(&manifest_path("scenes/cornell.gltf")).unwrap();
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    // 5 walls and the light: 2 triangles each; 2 boxes: 12 each.
    assert_eq!(scene.triangles.len(), 36);

    assert_eq!(scene.cameras.len(), 1);
    let camera = scene.camera(None).unwrap();
    assert_eq!(camera.name, "main");
    assert!((camera.yfov - 0.69).abs() < 1e-6);
    assert_close(camera.position(), v(0.5, 0.5, 2.1), 1e-6, "camera position");
    assert_close(-camera.camera_to_world.z_axis.truncate(), Vec3::NEG_Z, 1e-6, "camera forward");

    let emissive = scene.emissive_triangles();
    assert_eq!(emissive.len(), 2);
    for &t in &emissive {
        let material = &scene.materials[scene.triangles[t as usize].material as usize];
        assert_close(material.emission, v(17.0, 14.45, 10.2), 1e-4, "light emission");
        assert!(!material.double_sided);
        assert_close(geometric_normal(&scene, t as usize), Vec3::NEG_Y, 1e-6, "light face");
        for i in scene.triangles[t as usize].indices {
            let vertex = scene.vertices[i as usize];
            assert_close(vertex.normal, Vec3::NEG_Y, 1e-6, "light normal");
            assert!((vertex.position.y - 0.998).abs() < 1e-6);
        }
    }
    for vertex in &scene.vertices {
        assert!((vertex.normal.length() - 1.0).abs() < 1e-5, "normal {}", vertex.normal);
    }
    // Walls face inward: red (x = 0) towards +x, green (x = 1) towards -x.
    for (name, inward) in [("red", Vec3::X), ("green", Vec3::NEG_X)] {
        let m = scene.materials.iter().position(|m| m.name == name).unwrap() as u32;
        let walls: Vec<usize> = (0..scene.triangles.len()).filter(|&t| scene.triangles[t].material == m).collect();
        assert_eq!(walls.len(), 2);
        for t in walls {
            assert_close(geometric_normal(&scene, t), inward, 1e-6, name);
        }
    }
    let (lo, hi) = scene.bounds().unwrap();
    assert_close(lo, Vec3::ZERO, 1e-5, "bounds min");
    assert_close(hi, Vec3::ONE, 1e-5, "bounds max");
}

// ---------------------------------------------------------------------------------------
// Transforms

#[test]
fn nested_nodes_compose_transforms_and_shared_meshes_repeat() {
    let mut b = GltfBuilder::new();
    let mesh = b.add_simple_mesh("tri", &unit_triangle(), None);
    let child_t = v(0.1, 0.2, 0.3);
    let child_s = v(2.0, 0.5, 3.0);
    let parent_t = v(1.0, 2.0, 3.0);
    let parent_r = Quat::from_axis_angle(v(1.0, 2.0, 3.0).normalize(), 0.9);
    let child =
        b.add_node(&NodeDesc { mesh: Some(mesh), translation: child_t, scale: child_s, ..NodeDesc::new("child") });
    b.add_node(&NodeDesc {
        translation: parent_t,
        rotation: parent_r,
        children: vec![child],
        ..NodeDesc::new("parent")
    });
    let twin_t = v(10.0, 0.0, 0.0);
    b.add_node(&NodeDesc { mesh: Some(mesh), translation: twin_t, ..NodeDesc::new("twin") });
    let scene = load_text(&b.finish()).unwrap();

    assert_eq!(scene.triangles.len(), 2, "the mesh is drawn under both nodes");
    let world = Mat4::from_translation(parent_t)
        * Mat4::from_quat(parent_r)
        * Mat4::from_translation(child_t)
        * Mat4::from_scale(child_s);
    let normal_matrix = Mat3::from_mat4(world).inverse().transpose();
    let local = unit_triangle();
    for (corner, &i) in scene.triangles[0].indices.iter().enumerate() {
        let vertex = scene.vertices[i as usize];
        let expected = world.transform_point3(Vec3::from(local.positions[corner]));
        assert_close(vertex.position, expected, 1e-5, "nested position");
        let expected_n = (normal_matrix * Vec3::from(local.normals[corner])).normalize();
        assert_close(vertex.normal, expected_n, 1e-5, "nested normal");
    }
    for (corner, p) in scene.triangle_positions(1).into_iter().enumerate() {
        assert_close(p, Vec3::from(local.positions[corner]) + twin_t, 1e-6, "twin position");
    }
}

#[test]
fn mirror_transform_keeps_front_face_on_normal_side() {
    let mut b = GltfBuilder::new();
    let with_normals = b.add_simple_mesh("tri", &unit_triangle(), None);
    let flat = MeshData { normals: vec![], ..unit_triangle() };
    let without_normals = b.add_simple_mesh("flat tri", &flat, None);
    let mirror = NodeDesc { scale: v(-2.0, 1.0, 1.0), rotation: Quat::from_rotation_y(0.4), ..NodeDesc::new("mirror") };
    b.add_node(&NodeDesc { mesh: Some(with_normals), ..mirror.clone() });
    b.add_node(&NodeDesc { mesh: Some(without_normals), ..mirror.clone() });
    let scene = load_text(&b.finish()).unwrap();

    // The stored +z normal goes through the inverse transpose; the geometric
    // (counter-clockwise) normal must agree with it, with and without stored normals.
    let world = Mat4::from_scale_rotation_translation(mirror.scale, mirror.rotation, Vec3::ZERO);
    let expected = (Mat3::from_mat4(world).inverse().transpose() * Vec3::Z).normalize();
    assert_eq!(scene.triangles.len(), 2);
    for t in 0..2 {
        assert_close(geometric_normal(&scene, t), expected, 1e-5, "mirrored front face");
        for i in scene.triangles[t].indices {
            assert_close(scene.vertices[i as usize].normal, expected, 1e-5, "mirrored normal");
        }
    }
}

// ---------------------------------------------------------------------------------------
// Containers: data URI, external .bin, GLB

/// A scene with indexed, textured and emissive geometry, a light and a camera.
fn varied_scene() -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let texture = b.add_texture_png(&tiny_png(), SamplerDesc::default());
    let mut textured = MaterialDesc::diffuse("textured", [1.0, 1.0, 1.0]);
    textured.base_color_texture = Some(texture);
    let textured = b.add_material(&textured);
    let lamp = b.add_material(&MaterialDesc::emitter("lamp", [1.0, 1.0, 1.0], 5.0));
    let floor = b.add_simple_mesh(
        "floor",
        &MeshData::quad([v(0., 0., 0.), v(0., 0., 1.), v(1., 0., 1.), v(1., 0., 0.)]),
        Some(textured),
    );
    let cube = b.add_simple_mesh("cube", &MeshData::cuboid(Vec3::ZERO, Vec3::ONE), Some(lamp));
    let light =
        b.add_light(&LightDesc { name: "bulb".into(), kind: LightKind::Point, color: [1.0; 3], intensity: 2.0 });
    let camera = b.add_camera("cam", 0.8, None);
    b.add_node(&NodeDesc { mesh: Some(floor), scale: v(4.0, 1.0, 4.0), ..NodeDesc::new("floor") });
    b.add_node(&NodeDesc { mesh: Some(cube), translation: v(1.0, 0.5, 1.0), ..NodeDesc::new("cube") });
    b.add_node(&NodeDesc { light: Some(light), translation: v(0.0, 3.0, 0.0), ..NodeDesc::new("bulb") });
    b.add_node(&NodeDesc { camera: Some(camera), translation: v(0.0, 1.0, 5.0), ..NodeDesc::new("cam") });
    b
}

/// 2 × 2 RGB PNG: red, green / blue, white.
fn tiny_png() -> Vec<u8> {
    let pixels = [[255, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 255]];
    let img = image::RgbImage::from_fn(2, 2, |x, y| image::Rgb(pixels[(y * 2 + x) as usize]));
    let mut png = std::io::Cursor::new(Vec::new());
    img.write_to(&mut png, image::ImageFormat::Png).unwrap();
    png.into_inner()
}

#[test]
fn data_uri_external_bin_and_glb_load_identically() {
    let dir = TempDir::new("formats");
    let embedded = dir.write("embedded.gltf", varied_scene().finish());
    let (text, bin) = varied_scene().finish_external("external%20data.bin");
    let external = dir.write("external.gltf", text);
    dir.write("external data.bin", bin);
    let glb_bytes = varied_scene().finish_glb();
    let glb = dir.write("binary.glb", &glb_bytes);

    let reference = load_gltf(&embedded).unwrap();
    assert_eq!(reference.triangles.len(), 2 + 12);
    let others = [
        load_gltf(&external).unwrap(),
        load_gltf(&glb).unwrap(),
        load_gltf_slice(&glb_bytes, None).unwrap(),
        load_gltf_slice(&std::fs::read(&embedded).unwrap(), None).unwrap(),
    ];
    for (i, scene) in others.iter().enumerate() {
        assert_eq!(scene.vertices, reference.vertices, "variant {i}");
        assert_eq!(scene.triangles, reference.triangles, "variant {i}");
        assert_eq!(scene.materials, reference.materials, "variant {i}");
        assert_eq!(scene.textures.len(), 1);
        assert_eq!(scene.textures[0].rgba8, reference.textures[0].rgba8);
        assert_eq!(scene.punctual_lights, reference.punctual_lights);
        assert_eq!(scene.cameras, reference.cameras);
    }
}

#[test]
fn textures_decode_to_rgba8_and_colour_textures_are_srgb() {
    let text = patch(&varied_scene().finish(), |doc| {
        doc["samplers"][0]["magFilter"] = 9728.into(); // NEAREST
        doc["samplers"][0]["wrapS"] = 33071.into(); // CLAMP_TO_EDGE
        doc["samplers"][0]["wrapT"] = 33648.into(); // MIRRORED_REPEAT
    });
    let scene = load_text(&text).unwrap();
    let tex = &scene.textures[0];
    assert_eq!((tex.width, tex.height), (2, 2));
    assert_eq!(tex.rgba8, [255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 255, 255, 255, 255, 255]);
    assert!(tex.srgb);
    assert!(tex.sampler.nearest);
    assert_eq!((tex.sampler.wrap_s, tex.sampler.wrap_t), (Wrap::ClampToEdge, Wrap::MirroredRepeat));
    let textured = scene.materials.iter().find(|m| m.name == "textured").unwrap();
    assert_eq!(textured.base_color_texture, Some(0));
    let lamp = scene.materials.iter().find(|m| m.name == "lamp").unwrap();
    assert_close(lamp.emission, Vec3::splat(5.0), 0.0, "emission × strength");
    assert_eq!((lamp.metallic, lamp.roughness), (0.0, 1.0));
}

#[test]
fn primitive_without_material_gets_one_default_material() {
    let mut b = builder_with_triangle();
    let white = b.add_material(&MaterialDesc::diffuse("white", [1.0; 3]));
    let mesh = b.add_simple_mesh("white tri", &unit_triangle(), Some(white));
    b.add_node(&NodeDesc { mesh: Some(mesh), ..NodeDesc::new("white") });
    let tri = b.add_simple_mesh("another tri", &unit_triangle(), None);
    b.add_node(&NodeDesc { mesh: Some(tri), ..NodeDesc::new("another") });
    let scene = load_text(&b.finish()).unwrap();
    assert_eq!(scene.materials.len(), 2, "one file material, one shared default");
    assert_eq!(scene.materials[0].name, "white");
    assert_eq!(scene.materials[1], shadowguide::scene::Material::default());
    let used: Vec<u32> = scene.triangles.iter().map(|t| t.material).collect();
    assert_eq!(used, [1, 0, 1]);
}

// ---------------------------------------------------------------------------------------
// Broken inputs

#[test]
fn nonexistent_file_is_an_io_error_naming_it() {
    let err = load_gltf(Path::new("/nonexistent/dir/missing.gltf")).unwrap_err();
    assert!(matches!(err, SceneError::Io { .. }), "{err}");
    assert!(err.to_string().contains("missing.gltf"), "{err}");
}

#[test]
fn invalid_json_is_a_gltf_error() {
    let err = load_gltf_slice(b"{ \"asset\": ", None).unwrap_err();
    assert!(matches!(err, SceneError::Gltf { .. }), "{err}");
    let dir = TempDir::new("json");
    let err = load_gltf(&dir.write("bad.gltf", "not json at all")).unwrap_err();
    assert!(matches!(err, SceneError::Gltf { .. }) && err.to_string().contains("bad.gltf"), "{err}");
}

#[test]
fn truncated_bin_is_rejected() {
    let dir = TempDir::new("truncated");
    let (text, bin) = builder_with_triangle().finish_external("t.bin");
    let path = dir.write("t.gltf", text);
    // Two bytes short: still shorter after padding to 4, which the gltf importer does first.
    dir.write("t.bin", &bin[..bin.len() - 2]);
    let err = load_gltf(&path).unwrap_err();
    match err {
        SceneError::TruncatedBuffer { buffer: 0, declared, actual, .. } => {
            assert_eq!((declared, actual), (bin.len(), bin.len() - 2));
        }
        other => panic!("expected TruncatedBuffer, got {other}"),
    }
    std::fs::remove_file(dir.0.join("t.bin")).unwrap();
    let err = load_gltf(&path).unwrap_err();
    assert!(matches!(err, SceneError::Io { .. }) && err.to_string().contains("t.bin"), "{err}");
}

#[test]
fn vertex_index_out_of_range_names_mesh_and_primitive() {
    let mut b = GltfBuilder::new();
    let bad = MeshData { indices: Some(vec![0, 1, 5]), ..unit_triangle() };
    let mesh = b.add_simple_mesh("broken", &bad, None);
    b.add_node(&NodeDesc { mesh: Some(mesh), ..NodeDesc::new("n") });
    let err = load_text(&b.finish()).unwrap_err();
    match &err {
        SceneError::IndexOutOfRange { mesh, primitive: 0, index: 5, vertex_count: 3, .. } => {
            assert!(mesh.contains("broken"), "{err}");
        }
        other => panic!("expected IndexOutOfRange, got {other}"),
    }
}

#[test]
fn unsupported_required_extension_is_rejected() {
    let text = patch(&builder_with_triangle().finish(), |doc| {
        doc["extensionsUsed"] = serde_json::json!(["KHR_draco_mesh_compression"]);
        doc["extensionsRequired"] = serde_json::json!(["KHR_draco_mesh_compression"]);
    });
    let err = load_text(&text).unwrap_err();
    assert!(matches!(err, SceneError::Gltf { .. }), "{err}");
    assert!(err.to_string().contains("KHR_draco_mesh_compression"), "{err}");
}

#[test]
fn primitive_without_position_is_rejected() {
    let text = patch(&builder_with_triangle().finish(), |doc| {
        doc["meshes"][0]["primitives"][0]["attributes"].as_object_mut().unwrap().remove("POSITION");
    });
    let err = load_text(&text).unwrap_err();
    match &err {
        SceneError::MissingPosition { mesh, primitive: 0, .. } => assert!(mesh.contains("tri"), "{err}"),
        other => panic!("expected MissingPosition, got {other}"),
    }
}

#[test]
fn points_only_scene_has_no_triangles_and_records_the_skip() {
    let mut b = GltfBuilder::new();
    let points =
        b.add_mesh("dots", &[PrimitiveDesc { data: &unit_triangle(), material: None, topology: Topology::Points }]);
    b.add_node(&NodeDesc { mesh: Some(points), ..NodeDesc::new("dots") });
    let err = load_text(&b.finish()).unwrap_err();
    match &err {
        SceneError::NoTriangles { warnings, .. } => {
            assert_eq!(warnings.len(), 1);
            assert!(warnings[0].contains("Points") && warnings[0].contains("dots"), "{warnings:?}");
        }
        other => panic!("expected NoTriangles, got {other}"),
    }
    assert!(err.to_string().contains("Points"), "{err}");
}

#[test]
fn skipped_primitives_are_warnings_when_triangles_remain() {
    let mut b = builder_with_triangle();
    let lines =
        b.add_mesh("wire", &[PrimitiveDesc { data: &unit_triangle(), material: None, topology: Topology::Lines }]);
    b.add_node(&NodeDesc { mesh: Some(lines), ..NodeDesc::new("wire") });
    let scene = load_text(&b.finish()).unwrap();
    assert_eq!(scene.triangles.len(), 1);
    assert_eq!(scene.warnings.len(), 1);
    assert!(scene.warnings[0].contains("Lines"), "{:?}", scene.warnings);
}

#[test]
fn external_uri_from_slice_needs_a_base() {
    let (text, bin) = builder_with_triangle().finish_external("side.bin");
    let err = load_text(&text).unwrap_err();
    match &err {
        SceneError::ExternalUri { uri, .. } => assert_eq!(uri, "side.bin"),
        other => panic!("expected ExternalUri, got {other}"),
    }
    let dir = TempDir::new("base");
    dir.write("side.bin", bin);
    let scene = load_gltf_slice(text.as_bytes(), Some(&dir.0)).unwrap();
    assert_eq!(scene.triangles.len(), 1);
}

#[test]
fn non_finite_world_positions_are_rejected() {
    let mut b = GltfBuilder::new();
    let mesh = b.add_simple_mesh("huge", &unit_triangle(), None);
    b.add_node(&NodeDesc { mesh: Some(mesh), scale: Vec3::splat(1e30), ..NodeDesc::new("a") });
    let inner = b.add_node(&NodeDesc { mesh: Some(mesh), scale: Vec3::splat(1e30), ..NodeDesc::new("b") });
    b.add_node(&NodeDesc { children: vec![inner], scale: Vec3::splat(1e30), ..NodeDesc::new("c") });
    let err = load_text(&b.finish()).unwrap_err();
    assert!(matches!(err, SceneError::NonFinitePosition { .. }), "{err}");
}

#[test]
fn accessor_past_its_buffer_view_is_rejected() {
    let text = patch(&builder_with_triangle().finish(), |doc| doc["accessors"][0]["count"] = 100.into());
    let err = load_text(&text).unwrap_err();
    assert!(matches!(err, SceneError::InvalidAccessor { accessor: 0, .. }), "{err}");
}

#[test]
fn cyclic_hierarchy_is_rejected() {
    let text = patch(&builder_with_triangle().finish(), |doc| doc["nodes"][0]["children"] = serde_json::json!([0]));
    let err = load_text(&text).unwrap_err();
    assert!(matches!(err, SceneError::BadHierarchy { .. }), "{err}");
}

/// Truncations and byte flips of valid files: every one must come back as a value, and
/// never through the panic guard (which would mean a check is missing).
#[test]
fn corrupted_inputs_never_panic() {
    let glb = varied_scene().finish_glb();
    let text = varied_scene().finish().into_bytes();
    let mut inputs: Vec<Vec<u8>> = vec![vec![], b"glTF".to_vec(), b"{}".to_vec()];
    for source in [&glb, &text] {
        for cut in (0..source.len()).step_by(97) {
            inputs.push(source[..cut].to_vec());
        }
    }
    // Flip bytes in the GLB's JSON and binary parts (deterministic LCG positions).
    let mut state = 12345u64;
    for _ in 0..400 {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let mut bytes = glb.clone();
        let at = (state >> 33) as usize % bytes.len();
        bytes[at] ^= 1 << ((state >> 29) & 7);
        inputs.push(bytes);
    }
    for (i, bytes) in inputs.iter().enumerate() {
        if let Err(err) = load_gltf_slice(bytes, None) {
            assert!(!matches!(err, SceneError::Panic { .. }), "input {i}: {err}");
        }
    }
}

#[test]
fn json_mutations_never_panic() {
    let base: Value = serde_json::from_str(&varied_scene().finish()).unwrap();
    let mutations: Vec<fn(&mut Value)> = vec![
        |d| d["accessors"][0]["componentType"] = 5121.into(),
        |d| d["accessors"][0]["type"] = "VEC2".into(),
        |d| d["accessors"][1]["type"] = "SCALAR".into(),
        |d| d["accessors"][2]["byteOffset"] = 1_000_000.into(),
        |d| d["bufferViews"][0]["byteStride"] = 4.into(),
        |d| d["bufferViews"][0]["byteOffset"] = 99_999.into(),
        |d| d["bufferViews"][1]["byteLength"] = u64::MAX.into(),
        |d| d["meshes"][0]["primitives"][0]["indices"] = 999.into(),
        |d| d["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 999.into(),
        |d| d["meshes"][0]["primitives"][0]["mode"] = 42.into(),
        |d| d["meshes"][0]["primitives"][0]["material"] = 999.into(),
        |d| d["nodes"][0]["mesh"] = 999.into(),
        |d| d["nodes"][0]["children"] = serde_json::json!([1, 1]),
        |d| d["nodes"][1]["children"] = serde_json::json!([0]),
        |d| d["scene"] = 7.into(),
        |d| d["textures"][0]["source"] = 999.into(),
        |d| d["images"][0]["bufferView"] = 999.into(),
        |d| d["images"][0] = serde_json::json!({ "uri": "data:image/png;base64,AAAA" }),
        |d| d["images"][0] = serde_json::json!({ "uri": "http://example.invalid/x.png" }),
        |d| d["buffers"][0]["uri"] = "data:application/octet-stream;base64,@@@".into(),
        |d| d["cameras"][0]["type"] = "orthographic".into(),
        |d| d["extensions"]["KHR_lights_punctual"]["lights"][0]["type"] = "spot".into(),
        |d| d["nodes"][2]["extensions"]["KHR_lights_punctual"]["light"] = 9.into(),
        |d| {
            // All-sparse POSITION claiming 2^40 vertices: must be refused, not allocated.
            let accessor = d["accessors"][0].as_object_mut().unwrap();
            accessor.remove("bufferView");
            accessor.insert("count".into(), (1u64 << 40).into());
            accessor.insert(
                "sparse".into(),
                serde_json::json!({
                    "count": 1,
                    "indices": { "bufferView": 1, "componentType": 5125 },
                    "values": { "bufferView": 1 }
                }),
            );
        },
        |d| {
            d["accessors"][0]["sparse"] = serde_json::json!({
                "count": 3,
                "indices": { "bufferView": 0, "componentType": 5123, "byteOffset": 40 },
                "values": { "bufferView": 0, "byteOffset": 1000 }
            })
        },
    ];
    for (i, mutate) in mutations.iter().enumerate() {
        let mut doc = base.clone();
        mutate(&mut doc);
        assert_no_panic(&doc, &format!("mutation {i}"));
    }

    // Random leaves replaced by awkward values (deterministic LCG).
    let leaves = leaf_pointers(&base, String::new());
    let awkward = serde_json::json!([
        0,
        1,
        2,
        3,
        -1,
        7,
        65535,
        1u64 << 40,
        1e38,
        5121,
        5126,
        34962,
        "SCALAR",
        "VEC2",
        "MAT4",
        null
    ]);
    let awkward = awkward.as_array().unwrap();
    let mut state = 99u64;
    let mut next = || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 33) as usize
    };
    for round in 0..1500 {
        let mut doc = base.clone();
        for _ in 0..1 + next() % 3 {
            let pointer = &leaves[next() % leaves.len()];
            *doc.pointer_mut(pointer).unwrap() = awkward[next() % awkward.len()].clone();
        }
        assert_no_panic(&doc, &format!("random round {round}"));
    }
}

fn assert_no_panic(doc: &Value, what: &str) {
    let text = serde_json::to_string(doc).unwrap();
    if let Err(err @ SceneError::Panic { .. }) = load_text(&text) {
        panic!("{what}: {err}\n{text}");
    }
}

/// JSON pointers to every number, string and bool in `v`.
fn leaf_pointers(v: &Value, at: String) -> Vec<String> {
    match v {
        Value::Array(items) => {
            items.iter().enumerate().flat_map(|(i, x)| leaf_pointers(x, format!("{at}/{i}"))).collect()
        }
        Value::Object(map) => map
            .iter()
            .flat_map(|(k, x)| leaf_pointers(x, format!("{at}/{}", k.replace('~', "~0").replace('/', "~1"))))
            .collect(),
        Value::Null => vec![],
        _ => vec![at],
    }
}

// ---------------------------------------------------------------------------------------
// Lights and cameras

#[test]
fn point_and_spot_lights() {
    let mut b = builder_with_triangle();
    let color = [1.0, 0.5, 0.25];
    let point = b.add_light(&LightDesc { name: "p".into(), kind: LightKind::Point, color, intensity: 4.0 });
    let spot_kind = LightKind::Spot { inner_cone: 0.3, outer_cone: 0.6 };
    let spot = b.add_light(&LightDesc { name: "s".into(), kind: spot_kind, color, intensity: 4.0 });
    let sun = b.add_light(&LightDesc { name: "sun".into(), kind: LightKind::Directional, color, intensity: 1.0 });
    b.add_node(&NodeDesc { light: Some(point), translation: v(1.0, 2.0, 3.0), ..NodeDesc::new("point") });
    let spot_node = b.add_node(&NodeDesc { light: Some(spot), translation: v(0.0, 0.0, 1.0), ..NodeDesc::new("spot") });
    b.add_node(&NodeDesc {
        rotation: Quat::from_rotation_x(std::f32::consts::FRAC_PI_2),
        translation: v(5.0, 0.0, 0.0),
        children: vec![spot_node],
        ..NodeDesc::new("turn")
    });
    b.add_node(&NodeDesc { light: Some(sun), ..NodeDesc::new("sun") });
    let scene = load_text(&b.finish()).unwrap();

    assert_eq!(scene.punctual_lights.len(), 2, "directional skipped");
    assert!(scene.warnings.iter().any(|w| w.contains("directional")), "{:?}", scene.warnings);
    let p = scene.punctual_lights.iter().find(|l| l.name == "p").unwrap();
    assert_eq!(p.kind, PunctualKind::Point);
    assert_close(p.intensity, v(4.0, 2.0, 1.0), 0.0, "point intensity");
    assert_close(p.position, v(1.0, 2.0, 3.0), 1e-6, "point position");

    let s = scene.punctual_lights.iter().find(|l| l.name == "s").unwrap();
    assert_eq!(s.kind, PunctualKind::Spot { inner_cone: 0.3, outer_cone: 0.6 });
    assert_close(s.intensity, v(4.0, 2.0, 1.0), 0.0, "spot intensity");
    // +90° about x takes -z to +y, and the child's (0,0,1) offset to (0,-1,0).
    assert_close(s.direction, Vec3::Y, 1e-6, "spot direction");
    assert_close(s.position, v(5.0, -1.0, 0.0), 1e-6, "spot position");
}

/// What of a material the renderer leaves out (a metallic-roughness or normal texture, alpha
/// masking or blending) is one warning naming the material and the parts; vertex colours one naming
/// the primitive. A file without them loads without a warning.
#[test]
fn material_parts_that_are_not_rendered_are_warnings_naming_them() {
    let text = varied_scene().finish();
    assert!(load_text(&text).unwrap().warnings.is_empty());
    let patched = patch(&text, |d| {
        let m = &mut d["materials"][0];
        m["normalTexture"] = serde_json::json!({ "index": 0 });
        m["pbrMetallicRoughness"]["metallicRoughnessTexture"] = serde_json::json!({ "index": 0 });
        m["alphaMode"] = "MASK".into();
        let attributes = &mut d["meshes"][0]["primitives"][0]["attributes"];
        attributes["COLOR_0"] = attributes["POSITION"].clone();
    });
    let warnings = load_text(&patched).unwrap().warnings;
    assert_eq!(warnings.len(), 2, "{warnings:?}");
    let material = warnings.iter().find(|w| w.contains("material \"textured\"")).expect("the material's warning");
    for part in ["metallicRoughnessTexture", "normalTexture", "alphaMode MASK"] {
        assert!(material.contains(part), "{material}");
    }
    assert!(warnings.iter().any(|w| w.contains("COLOR_0") && w.contains("floor")), "{warnings:?}");
}

/// Extensions the file uses but the loader does not render are one warning naming them; the
/// rendered ones (lights, emissive strength) are not.
#[test]
fn extensions_that_are_not_rendered_are_a_warning_naming_them() {
    let text = builder_with_triangle().finish();
    let used = |names: &[&str]| {
        let doc = patch(&text, |d| d["extensionsUsed"] = serde_json::json!(names));
        load_text(&doc).unwrap().warnings
    };
    assert!(used(&["KHR_lights_punctual", "KHR_materials_emissive_strength"]).is_empty());
    let warnings = used(&["KHR_texture_transform", "KHR_lights_punctual", "KHR_materials_transmission"]);
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(
        warnings[0].contains("KHR_texture_transform, KHR_materials_transmission") && !warnings[0].contains("punctual"),
        "{warnings:?}"
    );
}

/// A light's range (a falloff to zero at that distance) is not rendered: the load says so, naming
/// the light, and keeps the light.
#[test]
fn a_lights_range_is_a_warning_naming_it() {
    let mut b = builder_with_triangle();
    let light =
        b.add_light(&LightDesc { name: "lamp".into(), kind: LightKind::Point, color: [1.0; 3], intensity: 2.0 });
    b.add_node(&NodeDesc { light: Some(light), ..NodeDesc::new("lamp node") });
    let text = b.finish();
    let plain = load_text(&text).unwrap();
    assert!(plain.warnings.is_empty(), "{:?}", plain.warnings);
    let ranged = patch(&text, |d| d["extensions"]["KHR_lights_punctual"]["lights"][0]["range"] = 5.0.into());
    let scene = load_text(&ranged).unwrap();
    assert_eq!(scene.punctual_lights.len(), 1);
    assert!(scene.warnings.iter().any(|w| w.contains("lamp") && w.contains("range (5)")), "{:?}", scene.warnings);
}

/// A negative or non-finite intensity is an error that names the light and the file; so is a
/// negative emission, naming the material: the samplers would disagree about such a light.
#[test]
fn negative_or_non_finite_lights_and_emission_are_errors_naming_them() {
    for (intensity, color) in [(-2.0, [1.0, 1.0, 1.0]), (4.0, [1.0, -0.5, 1.0]), (1e30, [1e30, 1.0, 1.0])] {
        let mut b = builder_with_triangle();
        let light = b.add_light(&LightDesc { name: "bulb".into(), kind: LightKind::Point, color, intensity });
        b.add_node(&NodeDesc { light: Some(light), ..NodeDesc::new("lamp") });
        let err = load_text(&b.finish()).unwrap_err();
        assert!(matches!(err, SceneError::BadLight { .. }), "{err}");
        let text = err.to_string();
        assert!(text.contains("\"bulb\"") && text.contains("in-memory glTF"), "{text}");
    }
    for (emissive, strength) in [([1.0, -1.0, 0.0], 1.0), ([1.0, 1.0, 1.0], -3.0), ([1.0, 0.0, 2.0], 3e38)] {
        let mut b = GltfBuilder::new();
        let m = b.add_material(&MaterialDesc::emitter("glow", emissive, strength));
        let mesh = b.add_simple_mesh("tri", &unit_triangle(), Some(m));
        b.add_node(&NodeDesc { mesh: Some(mesh), ..NodeDesc::new("tri node") });
        let err = load_text(&b.finish()).unwrap_err();
        assert!(matches!(err, SceneError::BadEmission { .. }), "{emissive:?} × {strength}: {err}");
        assert!(err.to_string().contains("\"glow\""), "{err}");
    }
}

#[test]
fn cameras_by_name_first_and_framing() {
    let mut b = builder_with_triangle();
    let a = b.add_camera("a", 0.5, None);
    let second = b.add_camera("b", 0.7, Some(1.5));
    b.add_node(&NodeDesc { camera: Some(a), translation: v(0.0, 0.0, 4.0), ..NodeDesc::new("cam a") });
    b.add_node(&NodeDesc {
        camera: Some(second),
        scale: v(3.0, 2.0, 0.5),
        rotation: Quat::from_rotation_y(0.3),
        ..NodeDesc::new("cam b")
    });
    let scene = load_text(&b.finish()).unwrap();

    assert_eq!(scene.camera(None).unwrap().name, "a");
    let cam_b = scene.camera(Some("b")).unwrap();
    assert!((cam_b.yfov - 0.7).abs() < 1e-6);
    let rotation = Mat3::from_mat4(cam_b.camera_to_world);
    assert!((rotation.transpose() * rotation - Mat3::IDENTITY).abs_diff_eq(Mat3::ZERO, 1e-5), "scale removed");
    assert!((rotation.determinant() - 1.0).abs() < 1e-5);
    assert_close(rotation.z_axis, Quat::from_rotation_y(0.3) * Vec3::Z, 1e-5, "view axis kept");

    let err = scene.camera(Some("nope")).unwrap_err();
    match &err {
        SceneError::NoSuchCamera { name, available } => {
            assert_eq!(name, "nope");
            assert_eq!(available, &["a", "b"]);
        }
        other => panic!("expected NoSuchCamera, got {other}"),
    }
    let message = err.to_string();
    assert!(message.contains("nope") && message.contains("\"a\"") && message.contains("\"b\""), "{message}");
}

#[test]
fn camera_names_fall_back_to_node_then_index() {
    let mut b = builder_with_triangle();
    let c0 = b.add_camera("x", 0.5, None);
    let c1 = b.add_camera("y", 0.5, None);
    b.add_node(&NodeDesc { camera: Some(c0), ..NodeDesc::new("node name") });
    b.add_node(&NodeDesc { camera: Some(c1), ..NodeDesc::new("other") });
    let text = patch(&b.finish(), |doc| {
        doc["cameras"][0].as_object_mut().unwrap().remove("name");
        doc["cameras"][1].as_object_mut().unwrap().remove("name");
        doc["nodes"][2].as_object_mut().unwrap().remove("name");
    });
    let scene = load_text(&text).unwrap();
    let names: Vec<&str> = scene.cameras.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["node name", "camera 1"]);
}

#[test]
fn orthographic_cameras_are_skipped_with_a_warning() {
    let mut b = builder_with_triangle();
    let c = b.add_camera("ortho", 0.5, None);
    b.add_node(&NodeDesc { camera: Some(c), ..NodeDesc::new("o") });
    let text = patch(&b.finish(), |doc| {
        doc["cameras"][0] = serde_json::json!({
            "name": "ortho", "type": "orthographic",
            "orthographic": { "xmag": 1.0, "ymag": 1.0, "znear": 0.1, "zfar": 10.0 }
        });
    });
    let scene = load_text(&text).unwrap();
    assert!(scene.cameras.is_empty());
    assert!(scene.warnings.iter().any(|w| w.contains("orthographic")), "{:?}", scene.warnings);
}

#[test]
fn scene_without_cameras_gets_a_framing_camera() {
    let mut b = GltfBuilder::new();
    let cube = b.add_simple_mesh("cube", &MeshData::cuboid(v(-1.0, 0.0, 2.0), v(3.0, 1.0, 4.0)), None);
    b.add_node(&NodeDesc { mesh: Some(cube), ..NodeDesc::new("cube") });
    let scene = load_text(&b.finish()).unwrap();
    assert!(scene.cameras.is_empty());
    let camera = scene.camera(None).unwrap();
    let (lo, hi) = scene.bounds().unwrap();
    let eye = camera.position();
    assert!(eye.cmplt(lo).any() || eye.cmpgt(hi).any(), "eye {eye} inside bounds");
    let forward = -camera.camera_to_world.z_axis.truncate();
    assert_close(forward, ((lo + hi) * 0.5 - eye).normalize(), 1e-5, "looks at the centre");
}

// ---------------------------------------------------------------------------------------
// Topologies and normals

fn load_topology(data: &MeshData, topology: Topology) -> Scene {
    let mut b = GltfBuilder::new();
    let mesh = b.add_mesh("m", &[PrimitiveDesc { data, material: None, topology }]);
    b.add_node(&NodeDesc { mesh: Some(mesh), ..NodeDesc::new("m") });
    load_text(&b.finish()).unwrap()
}

fn assert_all_face(scene: &Scene, n: Vec3) {
    for t in 0..scene.triangles.len() {
        assert_close(geometric_normal(scene, t), n, 1e-6, &format!("triangle {t}"));
    }
}

#[test]
fn strips_and_fans_become_counter_clockwise_triangles() {
    // A zigzag strip up the y axis, and a fan around the origin; both face +z.
    let strip = MeshData {
        positions: vec![[0., 0., 0.], [1., 0., 0.], [0., 1., 0.], [1., 1., 0.], [0., 2., 0.], [1., 2., 0.]],
        indices: Some(vec![0, 1, 2, 3, 4, 5]),
        ..MeshData::default()
    };
    let scene = load_topology(&strip, Topology::TriangleStrip);
    assert_eq!(scene.triangles.len(), 4);
    assert_all_face(&scene, Vec3::Z);

    let fan = MeshData {
        positions: vec![[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.], [-1., 1., 0.], [-1., 0., 0.]],
        indices: None,
        ..MeshData::default()
    };
    let scene = load_topology(&fan, Topology::TriangleFan);
    assert_eq!(scene.triangles.len(), 4);
    assert_all_face(&scene, Vec3::Z);
}

#[test]
fn non_indexed_triangles_without_normals_get_flat_normals() {
    let soup = MeshData {
        positions: vec![[0., 0., 0.], [1., 0., 0.], [0., 1., 0.], [0., 0., 0.], [0., 0., 1.], [1., 0., 0.]],
        indices: None,
        ..MeshData::default()
    };
    let scene = load_topology(&soup, Topology::Triangles);
    assert_eq!(scene.triangles.len(), 2);
    assert_eq!(scene.vertices.len(), 6);
    let expected = [Vec3::Z, Vec3::Y];
    for (t, n) in expected.into_iter().enumerate() {
        for i in scene.triangles[t].indices {
            assert_close(scene.vertices[i as usize].normal, n, 1e-6, "flat normal");
        }
    }
}

#[test]
fn degenerate_normals_fall_back_to_the_face_normal() {
    // Two triangles share vertex 0, whose stored normal is zero: each gets its own copy
    // with its face normal; vertices with good normals stay shared.
    let data = MeshData {
        positions: vec![[0., 0., 0.], [1., 0., 0.], [0., 1., 0.], [0., 0., 1.]],
        normals: vec![[0., 0., 0.], [0., 0., 1.], [0., 0., 1.], [0., 0., 1.]],
        uvs: vec![],
        indices: Some(vec![0, 1, 2, 0, 3, 1]),
    };
    let scene = load_topology(&data, Topology::Triangles);
    assert_eq!(scene.triangles.len(), 2);
    assert_eq!(scene.vertices.len(), 5);
    let [t0, t1] = [scene.triangles[0].indices, scene.triangles[1].indices];
    assert_close(scene.vertices[t0[0] as usize].normal, Vec3::Z, 1e-6, "face normal of t0");
    assert_close(scene.vertices[t1[0] as usize].normal, Vec3::Y, 1e-6, "face normal of t1");
    assert_eq!(t0[1], t1[2], "vertex 1 is shared");
}
