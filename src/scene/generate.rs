//! Deterministic generators for the built-in scenes, and [`GltfBuilder`], a small glTF 2.0
//! writer they share.
//!
//! Output is byte-identical on every run: numbers are written in their shortest
//! round-trip form and object keys are sorted before serializing (so the result does not
//! depend on serde_json's `preserve_order` feature).

use base64::Engine as _;
use glam::{Quat, Vec3};
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::ImageEncoder as _;
use serde_json::{json, Map, Value};

/// Names accepted by [`generate`] whose output is committed under `scenes/`.
pub const NAMES: &[&str] = &["cornell", "maze", "street", "punctual", "textured"];

/// Names accepted by [`generate`] whose output is too large to commit: benchmarks generate them
/// on demand (`shadowguide scene terrain --out /tmp/terrain.gltf`).
pub const ON_DEMAND: &[&str] = &["terrain"];

/// The `.gltf` text of the built-in scene `name`, or None for an unknown name.
pub fn generate(name: &str) -> Option<String> {
    match name {
        "cornell" => Some(cornell().finish()),
        "maze" => Some(maze().finish()),
        "street" => Some(street().finish()),
        "punctual" => Some(punctual().finish()),
        "textured" => Some(textured().finish()),
        "terrain" => Some(terrain(708).finish()),
        _ => None,
    }
}

// ---------------------------------------------------------------------------------------
// Geometry

/// Vertex data of one primitive. `normals` and `uvs` are either empty (attribute
/// omitted) or one per position; `indices: None` writes a non-indexed primitive.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshData {
    pub positions: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    pub uvs: Vec<[f32; 2]>,
    pub indices: Option<Vec<u32>>,
}

impl MeshData {
    /// A planar quad with corners `p` in counter-clockwise order seen from the front;
    /// flat normals, uvs (0,0) (1,0) (1,1) (0,1).
    pub fn quad(p: [Vec3; 4]) -> Self {
        let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
        Self {
            positions: p.map(|v| v.to_array()).to_vec(),
            normals: vec![n.to_array(); 4],
            uvs: vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
            indices: Some(vec![0, 1, 2, 0, 2, 3]),
        }
    }

    /// The axis-aligned box `[min, max]`, faces outward, 24 vertices with flat normals.
    pub fn cuboid(min: Vec3, max: Vec3) -> Self {
        let mut mesh = Self::default();
        for face in cuboid_faces(min, max) {
            mesh.append(&Self::quad(face));
        }
        mesh
    }

    /// The inside of the box `[min, max]`: its six faces facing inward, a closed room.
    pub fn room(min: Vec3, max: Vec3) -> [Self; 6] {
        cuboid_faces(min, max).map(|[a, b, c, d]| Self::quad([a, d, c, b]))
    }

    /// The same mesh with texture coordinates `uv × scale + offset`: tiling (scale > 1 with a
    /// repeating sampler) or reaching past [0, 1] (to show a clamping one).
    pub fn with_uv_transform(mut self, scale: [f32; 2], offset: [f32; 2]) -> Self {
        for uv in &mut self.uvs {
            *uv = [uv[0] * scale[0] + offset[0], uv[1] * scale[1] + offset[1]];
        }
        self
    }

    /// The same mesh without texture coordinates (for untextured materials).
    pub fn without_uvs(self) -> Self {
        Self { uvs: Vec::new(), ..self }
    }

    /// Adds `other`'s vertices and (offset) indices. Both must be indexed and agree on
    /// which attributes they carry.
    pub fn append(&mut self, other: &MeshData) {
        let base = self.positions.len() as u32;
        let indices = self.indices.get_or_insert_with(Vec::new);
        let other_indices = other.indices.as_ref().expect("append needs indexed meshes");
        indices.extend(other_indices.iter().map(|i| i + base));
        self.positions.extend_from_slice(&other.positions);
        self.normals.extend_from_slice(&other.normals);
        self.uvs.extend_from_slice(&other.uvs);
    }
}

/// The faces of the box `[min, max]` in the order +x, -x, +y, -y, +z, -z, each with its
/// corners counter-clockwise as seen from outside.
fn cuboid_faces(min: Vec3, max: Vec3) -> [[Vec3; 4]; 6] {
    let corner = |x: bool, y: bool, z: bool| {
        Vec3::new(if x { max.x } else { min.x }, if y { max.y } else { min.y }, if z { max.z } else { min.z })
    };
    let (f, t) = (false, true);
    [
        [corner(t, f, f), corner(t, t, f), corner(t, t, t), corner(t, f, t)], // +x
        [corner(f, f, f), corner(f, f, t), corner(f, t, t), corner(f, t, f)], // -x
        [corner(f, t, f), corner(f, t, t), corner(t, t, t), corner(t, t, f)], // +y
        [corner(f, f, f), corner(t, f, f), corner(t, f, t), corner(f, f, t)], // -y
        [corner(f, f, t), corner(t, f, t), corner(t, t, t), corner(f, t, t)], // +z
        [corner(f, f, f), corner(f, t, f), corner(t, t, f), corner(t, f, f)], // -z
    ]
}

/// glTF primitive topology (`mode`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Topology {
    Points = 0,
    Lines = 1,
    Triangles = 4,
    TriangleStrip = 5,
    TriangleFan = 6,
}

/// One primitive of a mesh.
#[derive(Clone, Copy, Debug)]
pub struct PrimitiveDesc<'a> {
    pub data: &'a MeshData,
    /// A [`GltfBuilder::add_material`] index; None leaves the material unset.
    pub material: Option<usize>,
    pub topology: Topology,
}

// ---------------------------------------------------------------------------------------
// Materials, nodes, lights

#[derive(Clone, Debug, PartialEq)]
pub struct MaterialDesc {
    pub name: String,
    pub base_color: [f32; 4],
    pub base_color_texture: Option<usize>,
    pub metallic: f32,
    pub roughness: f32,
    pub emissive: [f32; 3],
    /// KHR_materials_emissive_strength; written only when not 1.
    pub emissive_strength: f32,
    pub emissive_texture: Option<usize>,
    pub double_sided: bool,
}

impl MaterialDesc {
    /// Rough dielectric (roughness 1, metallic 0) of linear colour `rgb`.
    pub fn diffuse(name: &str, rgb: [f32; 3]) -> Self {
        Self {
            name: name.into(),
            base_color: [rgb[0], rgb[1], rgb[2], 1.0],
            base_color_texture: None,
            metallic: 0.0,
            roughness: 1.0,
            emissive: [0.0; 3],
            emissive_strength: 1.0,
            emissive_texture: None,
            double_sided: false,
        }
    }

    /// Black, one-sided area emitter of radiance `rgb × strength`.
    pub fn emitter(name: &str, rgb: [f32; 3], strength: f32) -> Self {
        Self { emissive: rgb, emissive_strength: strength, ..Self::diffuse(name, [0.0; 3]) }
    }
}

/// A node; the transform is translation × rotation × scale. Children must be added before
/// their parent so their indices are known; nodes that are nobody's child become the
/// scene's roots.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeDesc {
    pub name: String,
    pub translation: Vec3,
    pub rotation: Quat,
    pub scale: Vec3,
    pub mesh: Option<usize>,
    pub camera: Option<usize>,
    pub light: Option<usize>,
    pub children: Vec<usize>,
}

impl NodeDesc {
    pub fn new(name: &str) -> Self {
        Self {
            name: name.into(),
            translation: Vec3::ZERO,
            rotation: Quat::IDENTITY,
            scale: Vec3::ONE,
            mesh: None,
            camera: None,
            light: None,
            children: Vec::new(),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightKind {
    Point,
    /// Cone half-angles, radians.
    Spot {
        inner_cone: f32,
        outer_cone: f32,
    },
    Directional,
}

#[derive(Clone, Debug, PartialEq)]
pub struct LightDesc {
    pub name: String,
    pub kind: LightKind,
    pub color: [f32; 3],
    pub intensity: f32,
}

/// Texture sampler: glTF filter / wrap constants, written as given.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SamplerDesc {
    pub nearest: bool,
    pub wrap_s: u32,
    pub wrap_t: u32,
}

impl SamplerDesc {
    pub const REPEAT: u32 = 10497;
    pub const CLAMP_TO_EDGE: u32 = 33071;
    pub const MIRRORED_REPEAT: u32 = 33648;
}

impl Default for SamplerDesc {
    fn default() -> Self {
        Self { nearest: false, wrap_s: Self::REPEAT, wrap_t: Self::REPEAT }
    }
}

// ---------------------------------------------------------------------------------------
// The builder

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_SHORT: u32 = 5123;
const UNSIGNED_INT: u32 = 5125;

const LIGHTS_PUNCTUAL: &str = "KHR_lights_punctual";
const EMISSIVE_STRENGTH: &str = "KHR_materials_emissive_strength";

/// Accumulates a glTF document with a single binary buffer. Each `add_*` returns the new
/// object's glTF index.
#[derive(Debug, Default)]
pub struct GltfBuilder {
    bin: Vec<u8>,
    buffer_views: Vec<Value>,
    accessors: Vec<Value>,
    meshes: Vec<Value>,
    materials: Vec<Value>,
    images: Vec<Value>,
    samplers: Vec<Value>,
    textures: Vec<Value>,
    nodes: Vec<Value>,
    is_child: Vec<bool>,
    cameras: Vec<Value>,
    lights: Vec<Value>,
    extensions_used: Vec<&'static str>,
}

impl GltfBuilder {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn add_material(&mut self, m: &MaterialDesc) -> usize {
        let mut pbr = json!({
            "baseColorFactor": nums(&m.base_color),
            "metallicFactor": num(m.metallic),
            "roughnessFactor": num(m.roughness),
        });
        if let Some(t) = m.base_color_texture {
            pbr["baseColorTexture"] = json!({ "index": t });
        }
        let mut material = json!({ "name": m.name, "pbrMetallicRoughness": pbr });
        if m.emissive != [0.0; 3] {
            material["emissiveFactor"] = nums(&m.emissive);
        }
        if let Some(t) = m.emissive_texture {
            material["emissiveTexture"] = json!({ "index": t });
        }
        if m.emissive_strength != 1.0 {
            material["extensions"] = json!({ EMISSIVE_STRENGTH: { "emissiveStrength": num(m.emissive_strength) } });
            self.use_extension(EMISSIVE_STRENGTH);
        }
        if m.double_sided {
            material["doubleSided"] = json!(true);
        }
        push(&mut self.materials, material)
    }

    /// A PNG image stored in the buffer and a texture sampling it.
    pub fn add_texture_png(&mut self, png: &[u8], sampler: SamplerDesc) -> usize {
        let view = self.add_view(png, None);
        let image = push(&mut self.images, json!({ "bufferView": view, "mimeType": "image/png" }));
        let filter = if sampler.nearest { 9728 } else { 9729 };
        let sampler = push(
            &mut self.samplers,
            json!({
                "magFilter": filter,
                "minFilter": filter,
                "wrapS": sampler.wrap_s,
                "wrapT": sampler.wrap_t,
            }),
        );
        push(&mut self.textures, json!({ "source": image, "sampler": sampler }))
    }

    /// A mesh of one triangle-list primitive.
    pub fn add_simple_mesh(&mut self, name: &str, data: &MeshData, material: Option<usize>) -> usize {
        self.add_mesh(name, &[PrimitiveDesc { data, material, topology: Topology::Triangles }])
    }

    pub fn add_mesh(&mut self, name: &str, primitives: &[PrimitiveDesc]) -> usize {
        let primitives: Vec<Value> = primitives.iter().map(|p| self.primitive(p)).collect();
        push(&mut self.meshes, json!({ "name": name, "primitives": primitives }))
    }

    fn primitive(&mut self, p: &PrimitiveDesc) -> Value {
        let d = p.data;
        let n = d.positions.len();
        assert!(n > 0, "a primitive needs vertices");
        assert!(d.normals.is_empty() || d.normals.len() == n, "one normal per position");
        assert!(d.uvs.is_empty() || d.uvs.len() == n, "one uv per position");

        let mut attributes = Map::new();
        attributes.insert("POSITION".into(), json!(self.add_vec3_accessor(&d.positions, true)));
        if !d.normals.is_empty() {
            attributes.insert("NORMAL".into(), json!(self.add_vec3_accessor(&d.normals, false)));
        }
        if !d.uvs.is_empty() {
            let bytes: Vec<u8> = d.uvs.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
            let view = self.add_view(&bytes, Some(ARRAY_BUFFER));
            let accessor = json!({ "bufferView": view, "componentType": FLOAT, "count": n, "type": "VEC2" });
            attributes.insert("TEXCOORD_0".into(), json!(push(&mut self.accessors, accessor)));
        }
        let mut primitive = json!({ "attributes": attributes });
        if let Some(indices) = &d.indices {
            primitive["indices"] = json!(self.add_index_accessor(indices));
        }
        if let Some(m) = p.material {
            primitive["material"] = json!(m);
        }
        if p.topology != Topology::Triangles {
            primitive["mode"] = json!(p.topology as u32);
        }
        primitive
    }

    /// `with_bounds`: POSITION accessors must carry min/max.
    fn add_vec3_accessor(&mut self, data: &[[f32; 3]], with_bounds: bool) -> usize {
        let bytes: Vec<u8> = data.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.add_view(&bytes, Some(ARRAY_BUFFER));
        let mut accessor = json!({ "bufferView": view, "componentType": FLOAT, "count": data.len(), "type": "VEC3" });
        if with_bounds {
            let (lo, hi) =
                data.iter().fold((Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)), |(lo, hi), &p| {
                    (lo.min(p.into()), hi.max(p.into()))
                });
            accessor["min"] = nums(&lo.to_array());
            accessor["max"] = nums(&hi.to_array());
        }
        push(&mut self.accessors, accessor)
    }

    /// 16-bit indices when they fit, else 32-bit.
    fn add_index_accessor(&mut self, indices: &[u32]) -> usize {
        let small = indices.iter().all(|&i| i <= u16::MAX as u32);
        let bytes: Vec<u8> = if small {
            indices.iter().flat_map(|&i| (i as u16).to_le_bytes()).collect()
        } else {
            indices.iter().flat_map(|&i| i.to_le_bytes()).collect()
        };
        let view = self.add_view(&bytes, Some(ELEMENT_ARRAY_BUFFER));
        let component = if small { UNSIGNED_SHORT } else { UNSIGNED_INT };
        let accessor =
            json!({ "bufferView": view, "componentType": component, "count": indices.len(), "type": "SCALAR" });
        push(&mut self.accessors, accessor)
    }

    /// Appends `bytes` to the buffer at a 4-byte aligned offset (every component type's
    /// alignment requirement) and returns the new buffer view.
    fn add_view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        pad_to_4(&mut self.bin, 0);
        let mut view = json!({ "buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len() });
        if let Some(target) = target {
            view["target"] = json!(target);
        }
        self.bin.extend_from_slice(bytes);
        push(&mut self.buffer_views, view)
    }

    /// A perspective camera; place it with a node (it looks down the node's -Z).
    pub fn add_camera(&mut self, name: &str, yfov: f32, aspect_ratio: Option<f32>) -> usize {
        let mut perspective = json!({ "yfov": num(yfov), "znear": 0.01 });
        if let Some(a) = aspect_ratio {
            perspective["aspectRatio"] = num(a);
        }
        push(&mut self.cameras, json!({ "name": name, "type": "perspective", "perspective": perspective }))
    }

    /// A KHR_lights_punctual light; place it with a node (spots point down its -Z).
    pub fn add_light(&mut self, light: &LightDesc) -> usize {
        let kind = match light.kind {
            LightKind::Point => "point",
            LightKind::Spot { .. } => "spot",
            LightKind::Directional => "directional",
        };
        let mut value = json!({
            "name": light.name,
            "type": kind,
            "color": nums(&light.color),
            "intensity": num(light.intensity),
        });
        if let LightKind::Spot { inner_cone, outer_cone } = light.kind {
            value["spot"] = json!({ "innerConeAngle": num(inner_cone), "outerConeAngle": num(outer_cone) });
        }
        self.use_extension(LIGHTS_PUNCTUAL);
        push(&mut self.lights, value)
    }

    pub fn add_node(&mut self, node: &NodeDesc) -> usize {
        let mut value = json!({ "name": node.name });
        if node.translation != Vec3::ZERO {
            value["translation"] = nums(&node.translation.to_array());
        }
        if node.rotation != Quat::IDENTITY {
            value["rotation"] = nums(&node.rotation.to_array());
        }
        if node.scale != Vec3::ONE {
            value["scale"] = nums(&node.scale.to_array());
        }
        if let Some(m) = node.mesh {
            value["mesh"] = json!(m);
        }
        if let Some(c) = node.camera {
            value["camera"] = json!(c);
        }
        if let Some(l) = node.light {
            value["extensions"] = json!({ LIGHTS_PUNCTUAL: { "light": l } });
        }
        if !node.children.is_empty() {
            value["children"] = json!(node.children);
            for &c in &node.children {
                self.is_child[c] = true;
            }
        }
        self.is_child.push(false);
        push(&mut self.nodes, value)
    }

    fn use_extension(&mut self, name: &'static str) {
        if !self.extensions_used.contains(&name) {
            self.extensions_used.push(name);
        }
    }

    /// `.gltf` text with the buffer embedded as a base64 data URI.
    pub fn finish(self) -> String {
        let uri = format!(
            "data:application/octet-stream;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(self.padded_bin())
        );
        self.document(Some(&uri), true)
    }

    /// `.gltf` text referring to the buffer as `bin_uri`, and the buffer's bytes to be
    /// written there.
    pub fn finish_external(self, bin_uri: &str) -> (String, Vec<u8>) {
        let bin = self.padded_bin();
        (self.document(Some(bin_uri), true), bin)
    }

    /// A binary glTF (GLB) container: a JSON chunk and a BIN chunk.
    pub fn finish_glb(self) -> Vec<u8> {
        let bin = self.padded_bin();
        let mut json = self.document(None, false).into_bytes();
        pad_to_4(&mut json, b' ');
        let total = 12 + 8 + json.len() + 8 + bin.len();
        let mut glb = Vec::with_capacity(total);
        glb.extend_from_slice(b"glTF");
        glb.extend_from_slice(&2u32.to_le_bytes());
        glb.extend_from_slice(&(total as u32).to_le_bytes());
        for (kind, chunk) in [(b"JSON", &json), (b"BIN\0", &bin)] {
            glb.extend_from_slice(&(chunk.len() as u32).to_le_bytes());
            glb.extend_from_slice(kind);
            glb.extend_from_slice(chunk);
        }
        glb
    }

    fn padded_bin(&self) -> Vec<u8> {
        let mut bin = self.bin.clone();
        pad_to_4(&mut bin, 0);
        bin
    }

    /// The JSON document; `uri: None` leaves the buffer to the GLB BIN chunk.
    fn document(self, uri: Option<&str>, pretty: bool) -> String {
        let mut buffer = json!({ "byteLength": self.padded_bin().len() });
        if let Some(uri) = uri {
            buffer["uri"] = json!(uri);
        }
        let roots: Vec<usize> = (0..self.nodes.len()).filter(|&i| !self.is_child[i]).collect();
        let mut root = json!({
            "asset": { "version": "2.0", "generator": "shadowguide scene generator" },
            "scene": 0,
            "scenes": [{ "nodes": roots }],
            "buffers": [buffer],
        });
        let arrays = [
            ("nodes", self.nodes),
            ("meshes", self.meshes),
            ("materials", self.materials),
            ("accessors", self.accessors),
            ("bufferViews", self.buffer_views),
            ("images", self.images),
            ("samplers", self.samplers),
            ("textures", self.textures),
            ("cameras", self.cameras),
        ];
        for (key, values) in arrays {
            if !values.is_empty() {
                root[key] = Value::Array(values);
            }
        }
        if !self.lights.is_empty() {
            root["extensions"] = json!({ LIGHTS_PUNCTUAL: { "lights": self.lights } });
        }
        if !self.extensions_used.is_empty() {
            let mut used = self.extensions_used;
            used.sort_unstable();
            root["extensionsUsed"] = json!(used);
        }
        root.sort_all_objects();
        let mut text = if pretty { serde_json::to_string_pretty(&root) } else { serde_json::to_string(&root) }
            .expect("a JSON value always serializes");
        if pretty {
            text.push('\n');
        }
        text
    }
}

fn push(list: &mut Vec<Value>, value: Value) -> usize {
    list.push(value);
    list.len() - 1
}

fn pad_to_4(bytes: &mut Vec<u8>, fill: u8) {
    while !bytes.len().is_multiple_of(4) {
        bytes.push(fill);
    }
}

/// An f32 as the JSON number with the same shortest decimal form (0.63, not
/// 0.6299999952316284), which parses back to the same f32.
fn num(x: f32) -> Value {
    let shortest: f64 = x.to_string().parse().expect("f32 Display output parses as f64");
    serde_json::Number::from_f64(shortest).map_or(Value::Null, Value::Number)
}

fn nums(xs: &[f32]) -> Value {
    Value::Array(xs.iter().map(|&x| num(x)).collect())
}

// ---------------------------------------------------------------------------------------
// Scenes

// ±17° about y as literal quaternions (sin, cos of 8.5°): libm's f32 sin/cos may differ
// by an ulp between platforms, and the committed file must match the generator everywhere.
const ROT_PLUS_17_Y: Quat = Quat::from_xyzw(0.0, 0.147_809_41, 0.0, 0.989_015_9);
const ROT_MINUS_17_Y: Quat = Quat::from_xyzw(0.0, -0.147_809_41, 0.0, 0.989_015_9);

/// A Cornell-like box: y up, room [0,1]^3 open towards +z where the camera stands, walls
/// facing inward, two white boxes and one downward-facing ceiling area light.
fn cornell() -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let white = b.add_material(&MaterialDesc::diffuse("white", [0.725, 0.71, 0.68]));
    let red = b.add_material(&MaterialDesc::diffuse("red", [0.63, 0.065, 0.05]));
    let green = b.add_material(&MaterialDesc::diffuse("green", [0.14, 0.45, 0.091]));
    let light = b.add_material(&MaterialDesc::emitter("light", [1.0, 0.85, 0.6], 17.0));

    let v = Vec3::new;
    // Nothing here is textured: leave texture coordinates out.
    let quad = |corners| MeshData::quad(corners).without_uvs();
    // Corners counter-clockwise as seen from inside the room.
    let mut white_walls = quad([v(0., 0., 0.), v(0., 0., 1.), v(1., 0., 1.), v(1., 0., 0.)]); // floor
    white_walls.append(&quad([v(0., 1., 0.), v(1., 1., 0.), v(1., 1., 1.), v(0., 1., 1.)])); // ceiling
    white_walls.append(&quad([v(0., 0., 0.), v(1., 0., 0.), v(1., 1., 0.), v(0., 1., 0.)])); // back
    let red_wall = quad([v(0., 0., 0.), v(0., 1., 0.), v(0., 1., 1.), v(0., 0., 1.)]);
    let green_wall = quad([v(1., 0., 0.), v(1., 0., 1.), v(1., 1., 1.), v(1., 1., 0.)]);
    let room = b.add_mesh(
        "room",
        &[
            PrimitiveDesc { data: &white_walls, material: Some(white), topology: Topology::Triangles },
            PrimitiveDesc { data: &red_wall, material: Some(red), topology: Topology::Triangles },
            PrimitiveDesc { data: &green_wall, material: Some(green), topology: Topology::Triangles },
        ],
    );

    // 0.25 × 0.25 just below the ceiling, facing down (counter-clockwise seen from below).
    let (lo, hi, y) = (0.375, 0.625, 0.998);
    let light_quad = quad([v(lo, y, lo), v(hi, y, lo), v(hi, y, hi), v(lo, y, hi)]);
    let light_mesh = b.add_simple_mesh("ceiling light", &light_quad, Some(light));

    // One unit cube, instanced twice with scale, rotation about y and translation.
    let cube =
        b.add_simple_mesh("box", &MeshData::cuboid(Vec3::splat(-0.5), Vec3::splat(0.5)).without_uvs(), Some(white));

    b.add_node(&NodeDesc { mesh: Some(room), ..NodeDesc::new("room") });
    b.add_node(&NodeDesc { mesh: Some(light_mesh), ..NodeDesc::new("ceiling light") });
    b.add_node(&NodeDesc {
        mesh: Some(cube),
        translation: v(0.68, 0.15, 0.66),
        rotation: ROT_MINUS_17_Y,
        scale: Vec3::splat(0.3),
        ..NodeDesc::new("short box")
    });
    b.add_node(&NodeDesc {
        mesh: Some(cube),
        translation: v(0.33, 0.3, 0.36),
        rotation: ROT_PLUS_17_Y,
        scale: v(0.3, 0.6, 0.3),
        ..NodeDesc::new("tall box")
    });
    let camera = b.add_camera("main", 0.69, Some(1.0));
    b.add_node(&NodeDesc { camera: Some(camera), translation: v(0.5, 0.5, 2.1), ..NodeDesc::new("camera") });
    b
}

/// A rolling height field of `n × n` quads (2n² triangles; n = 708 gives 1M) under a grid of
/// small emissive tiles: a large scene for trace benchmarks.
fn terrain(n: u32) -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let ground = b.add_material(&MaterialDesc::diffuse("ground", [0.5, 0.45, 0.4]));
    let lamp = b.add_material(&MaterialDesc::emitter("lamp", [1.0, 0.9, 0.7], 40.0));
    let height = |x: f32, z: f32| 0.08 * (9.0 * x).sin() * (7.0 * z).cos() + 0.02 * (31.0 * x + 17.0 * z).sin();
    let mut mesh = MeshData::default();
    for j in 0..=n {
        for i in 0..=n {
            let (x, z) = (i as f32 / n as f32, j as f32 / n as f32);
            mesh.positions.push([x, height(x, z), z]);
        }
    }
    let id = |i: u32, j: u32| j * (n + 1) + i;
    let mut indices = Vec::with_capacity(6 * (n * n) as usize);
    for j in 0..n {
        for i in 0..n {
            let (a, b1, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            indices.extend([a, d, c, a, c, b1]);
        }
    }
    mesh.indices = Some(indices);
    let ground_mesh = b.add_simple_mesh("ground", &mesh, Some(ground));
    b.add_node(&NodeDesc { mesh: Some(ground_mesh), ..NodeDesc::new("ground") });
    let mut tiles = MeshData::default();
    for k in 0..8 {
        for l in 0..8 {
            let (x, z) = (0.0625 + k as f32 / 8.0, 0.0625 + l as f32 / 8.0);
            let (s, y) = (0.01, 0.35);
            let v = Vec3::new;
            tiles.append(
                &MeshData::quad([v(x - s, y, z - s), v(x + s, y, z - s), v(x + s, y, z + s), v(x - s, y, z + s)])
                    .without_uvs(),
            );
        }
    }
    let tile_mesh = b.add_simple_mesh("lamps", &tiles, Some(lamp));
    b.add_node(&NodeDesc { mesh: Some(tile_mesh), ..NodeDesc::new("lamps") });
    let camera = b.add_camera("main", 0.8, None);
    b.add_node(&NodeDesc {
        camera: Some(camera),
        translation: Vec3::new(0.5, 0.6, 1.45),
        rotation: Quat::from_rotation_x(-0.45),
        ..NodeDesc::new("camera")
    });
    b
}

// ---------------------------------------------------------------------------------------
// Shared by the evaluation scenes

/// A deterministic stream of choices: splitmix64 from a fixed seed. Integer arithmetic only,
/// and floats made from 24 random bits (exact in f32), so every platform and every version of
/// every dependency draws the same scene — unlike `rand`, whose streams may change.
struct Choices(u64);

impl Choices {
    fn new(seed: u64) -> Self {
        Self(seed)
    }

    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (multiply-shift, no modulo bias worth the name for small n).
    fn below(&mut self, n: usize) -> usize {
        (((self.next_u64() >> 32) * n as u64) >> 32) as usize
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u32 << 24) as f32
    }

    /// Uniform in [lo, hi).
    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.unit()
    }

    fn chance(&mut self, p: f32) -> bool {
        self.unit() < p
    }
}

/// The rotation that turns a node's -Z (where cameras look and spots point) towards `forward`,
/// keeping +Y up. Made of scalar products, square roots and divisions only, which IEEE rounds
/// exactly, so it is bit-identical everywhere (libm's sin/cos need not be). The quaternion is
/// not renormalized: `Quat`'s SIMD dot product may sum in a different order on another CPU, and
/// from orthonormal axes it is unit length to rounding already.
fn look_rotation(forward: Vec3) -> Quat {
    let back = -forward.normalize();
    // Straight up or down, +Y cannot be "up"; any horizontal axis will do.
    let up_hint = if back.y.abs() > 0.999 { Vec3::Z } else { Vec3::Y };
    let right = up_hint.cross(back).normalize();
    let up = back.cross(right);
    Quat::from_rotation_axes(right, up, back)
}

/// A camera named `name` at `eye` looking at `target`.
fn add_look_at_camera(b: &mut GltfBuilder, name: &str, eye: Vec3, target: Vec3, yfov: f32) {
    let camera = b.add_camera(name, yfov, None);
    b.add_node(&NodeDesc {
        camera: Some(camera),
        translation: eye,
        rotation: look_rotation(target - eye),
        ..NodeDesc::new(name)
    });
}

/// A node showing one mesh.
fn add_mesh_node(b: &mut GltfBuilder, name: &str, mesh: usize) {
    b.add_node(&NodeDesc { mesh: Some(mesh), ..NodeDesc::new(name) });
}

/// A small square emitter of half-size `h` centred at `c`, facing down (a ceiling light).
fn down_facing_square(c: Vec3, h: f32) -> MeshData {
    let v = |dx: f32, dz: f32| Vec3::new(c.x + dx, c.y, c.z + dz);
    // Counter-clockwise seen from below.
    MeshData::quad([v(-h, -h), v(h, -h), v(h, h), v(-h, h)]).without_uvs()
}

/// A rectangle on a vertical facade: centre `c`, outward normal `n` (horizontal), `w` wide and
/// `h` tall, counter-clockwise seen from outside.
fn facade_rect(c: Vec3, n: Vec3, w: f32, h: f32) -> MeshData {
    // Tangent such that tangent × up = n: the quad's counter-clockwise normal.
    let t = Vec3::Y.cross(n) * (0.5 * w);
    let u = Vec3::new(0.0, 0.5 * h, 0.0);
    MeshData::quad([c - t - u, c + t - u, c + t + u, c - t + u]).without_uvs()
}

/// A set of emissive materials (every colour × every strength) and the quads that use each:
/// a thousand lights then need a few dozen materials and primitives, not a thousand.
struct EmitterPalette {
    name: &'static str,
    colours: &'static [(&'static str, [f32; 3])],
    strengths: &'static [f32],
    groups: Vec<MeshData>,
}

impl EmitterPalette {
    fn new(name: &'static str, colours: &'static [(&'static str, [f32; 3])], strengths: &'static [f32]) -> Self {
        Self { name, colours, strengths, groups: vec![MeshData::default(); colours.len() * strengths.len()] }
    }

    fn len(&self) -> usize {
        self.groups.len()
    }

    /// Adds `quad` with material `m` (an index below `len()`).
    fn add(&mut self, m: usize, quad: &MeshData) {
        self.groups[m].append(quad);
    }

    /// Adds `quad` with a material drawn uniformly from the palette.
    fn add_random(&mut self, c: &mut Choices, quad: &MeshData) {
        let m = c.below(self.len());
        self.add(m, quad);
    }

    /// One mesh with a primitive per material that got quads (unused ones are left out, so the
    /// file holds no unused objects).
    fn add_to(self, b: &mut GltfBuilder) -> usize {
        let mut parts = Vec::new();
        for (m, data) in self.groups.iter().enumerate() {
            if data.positions.is_empty() {
                continue;
            }
            let (colour_name, rgb) = self.colours[m / self.strengths.len()];
            let strength = self.strengths[m % self.strengths.len()];
            let name = format!("{} {colour_name} {strength}", self.name);
            parts.push((b.add_material(&MaterialDesc::emitter(&name, rgb, strength)), data));
        }
        let primitives: Vec<PrimitiveDesc> = parts
            .iter()
            .map(|&(material, data)| PrimitiveDesc { data, material: Some(material), topology: Topology::Triangles })
            .collect();
        b.add_mesh(self.name, &primitives)
    }
}

// ---------------------------------------------------------------------------------------
// maze: many lights, almost all of them occluded from any one room

/// Rooms per side of the maze, and the side of one room; tests place their probes with these.
pub const MAZE_ROOMS: usize = 10;
pub const MAZE_ROOM_SIZE: f32 = 2.0;
const MAZE_HEIGHT: f32 = 1.0;
const MAZE_WALL: f32 = 0.1;
const MAZE_DOOR_WIDTH: f32 = 0.5;
const MAZE_DOOR_HEIGHT: f32 = 0.8;

/// Ceiling-light colours and strengths: two decades of strength, so that a light's power says
/// little about whether it matters (visibility does).
const MAZE_LAMP_COLOURS: &[(&str, [f32; 3])] = &[
    ("warm", [1.0, 0.78, 0.54]),
    ("neutral", [1.0, 0.95, 0.88]),
    ("cool", [0.75, 0.85, 1.0]),
    ("red", [1.0, 0.3, 0.2]),
    ("green", [0.35, 1.0, 0.45]),
    ("blue", [0.3, 0.45, 1.0]),
];
const MAZE_LAMP_STRENGTHS: &[f32] = &[2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0];

/// The doorways of the maze, as the doorway's centre along its wall (None: solid wall).
/// `east[j * n + i]` is in the wall between rooms (i, j) and (i + 1, j) (at x = (i + 1)·size),
/// `north[j * n + i]` between (i, j) and (i, j + 1) (at z = (j + 1)·size).
struct MazeDoors {
    east: Vec<Option<f32>>,
    north: Vec<Option<f32>>,
}

/// A spanning tree over the n × n rooms by randomized depth-first search (the "recursive
/// backtracker"): every room is reachable, by exactly one path, so doorways rarely line up and
/// most rooms are out of sight of each other. Each doorway sits at a random place along its
/// wall, which breaks the remaining straight lines of sight.
fn maze_doors(n: usize, c: &mut Choices) -> MazeDoors {
    let mut doors = MazeDoors { east: vec![None; n * n], north: vec![None; n * n] };
    let margin = 0.5 * MAZE_WALL + 0.5 * MAZE_DOOR_WIDTH + 0.15;
    let mut visited = vec![false; n * n];
    visited[0] = true;
    let mut stack = vec![(0usize, 0usize)];
    while let Some(&(i, j)) = stack.last() {
        let mut next = Vec::with_capacity(4);
        if i + 1 < n && !visited[j * n + i + 1] {
            next.push((i + 1, j));
        }
        if i > 0 && !visited[j * n + i - 1] {
            next.push((i - 1, j));
        }
        if j + 1 < n && !visited[(j + 1) * n + i] {
            next.push((i, j + 1));
        }
        if j > 0 && !visited[(j - 1) * n + i] {
            next.push((i, j - 1));
        }
        if next.is_empty() {
            stack.pop();
            continue;
        }
        let (a, b) = next[c.below(next.len())];
        let along = c.range(margin, MAZE_ROOM_SIZE - margin);
        if a != i {
            doors.east[j * n + i.min(a)] = Some(along);
        } else {
            doors.north[j.min(b) * n + i] = Some(along);
        }
        visited[b * n + a] = true;
        stack.push((a, b));
    }
    doors
}

/// A wall on the grid line `line` (x = line when `along_z`, else z = line) from `from` to `to`
/// along it, as closed outward-facing boxes (no light leaks through seams); with a doorway
/// centred at `door`, three boxes: either side of it and the lintel above.
fn maze_wall(along_z: bool, line: f32, from: f32, to: f32, door: Option<f32>, out: &mut MeshData) {
    let h = 0.5 * MAZE_WALL;
    let mut piece = |a: f32, b: f32, y0: f32, y1: f32| {
        let (lo, hi) = if along_z {
            (Vec3::new(line - h, y0, a), Vec3::new(line + h, y1, b))
        } else {
            (Vec3::new(a, y0, line - h), Vec3::new(b, y1, line + h))
        };
        out.append(&MeshData::cuboid(lo, hi).without_uvs());
    };
    match door {
        None => piece(from, to, 0.0, MAZE_HEIGHT),
        Some(centre) => {
            let (l, r) = (centre - 0.5 * MAZE_DOOR_WIDTH, centre + 0.5 * MAZE_DOOR_WIDTH);
            piece(from, l, 0.0, MAZE_HEIGHT);
            piece(r, to, 0.0, MAZE_HEIGHT);
            piece(l, r, MAZE_DOOR_HEIGHT, MAZE_HEIGHT);
        }
    }
}

/// Every wall of the maze. Walls run the full length of their grid segment plus half a wall
/// thickness at each end, so walls meeting at a corner overlap instead of leaving a crack.
fn maze_walls(n: usize, doors: &MazeDoors) -> MeshData {
    let (s, h) = (MAZE_ROOM_SIZE, 0.5 * MAZE_WALL);
    let mut walls = MeshData::default();
    for k in 0..=n {
        let line = k as f32 * s;
        let inner = k > 0 && k < n;
        for m in 0..n {
            let from = m as f32 * s;
            let (lo, hi) = (from - h, from + s + h);
            // x = line, between rooms (k - 1, m) and (k, m).
            let door = if inner { doors.east[m * n + k - 1] } else { None };
            maze_wall(true, line, lo, hi, door.map(|d| from + d), &mut walls);
            // z = line, between rooms (m, k - 1) and (m, k).
            let door = if inner { doors.north[(k - 1) * n + m] } else { None };
            maze_wall(false, line, lo, hi, door.map(|d| from + d), &mut walls);
        }
    }
    walls
}

/// 4–8 small down-facing lights on each room's ceiling, in distinct cells of a 3 × 3 grid (so
/// they never overlap), of random size, colour and strength.
fn maze_lamps(n: usize, c: &mut Choices) -> EmitterPalette {
    let mut lamps = EmitterPalette::new("maze lamp", MAZE_LAMP_COLOURS, MAZE_LAMP_STRENGTHS);
    let margin = 0.25;
    let cell = (MAZE_ROOM_SIZE - 2.0 * margin) / 3.0;
    let y = MAZE_HEIGHT - 0.005;
    for j in 0..n {
        for i in 0..n {
            let mut cells: [usize; 9] = std::array::from_fn(|k| k);
            let count = 4 + c.below(5);
            for k in 0..count {
                let pick = k + c.below(9 - k);
                cells.swap(k, pick);
                let (cx, cz) = ((cells[k] % 3) as f32, (cells[k] / 3) as f32);
                let x = i as f32 * MAZE_ROOM_SIZE + margin + (cx + 0.5) * cell + c.range(-0.1, 0.1);
                let z = j as f32 * MAZE_ROOM_SIZE + margin + (cz + 0.5) * cell + c.range(-0.1, 0.1);
                let half = c.range(0.04, 0.1);
                lamps.add_random(c, &down_facing_square(Vec3::new(x, y, z), half));
            }
        }
    }
    lamps
}

/// A maze of `MAZE_ROOMS`² rooms (each `MAZE_ROOM_SIZE` square, ceiling height 1) joined by
/// doorways along a spanning tree, with ~1,200 small ceiling lights (two triangles each): from
/// any one room nearly every light is hidden behind walls. The case guiding is for: a sampler
/// that ignores visibility wastes almost every shadow ray here.
fn maze() -> GltfBuilder {
    let n = MAZE_ROOMS;
    let mut c = Choices::new(0x6d61_7a65); // "maze"
    let doors = maze_doors(n, &mut c);
    let lamps = maze_lamps(n, &mut c);

    let mut b = GltfBuilder::new();
    let plaster = b.add_material(&MaterialDesc::diffuse("plaster", [0.7, 0.68, 0.64]));
    let floor_material = b.add_material(&MaterialDesc::diffuse("floor", [0.4, 0.33, 0.27]));
    let ceiling_material = b.add_material(&MaterialDesc::diffuse("ceiling", [0.8, 0.8, 0.8]));

    let size = n as f32 * MAZE_ROOM_SIZE;
    let v = Vec3::new;
    let walls = maze_walls(n, &doors);
    // Counter-clockwise seen from above, and from below.
    let floor = MeshData::quad([v(0., 0., 0.), v(0., 0., size), v(size, 0., size), v(size, 0., 0.)]).without_uvs();
    let ceiling = MeshData::quad([
        v(0., MAZE_HEIGHT, 0.),
        v(size, MAZE_HEIGHT, 0.),
        v(size, MAZE_HEIGHT, size),
        v(0., MAZE_HEIGHT, size),
    ])
    .without_uvs();
    let part = |data, material| PrimitiveDesc { data, material: Some(material), topology: Topology::Triangles };
    let building =
        b.add_mesh("maze", &[part(&walls, plaster), part(&floor, floor_material), part(&ceiling, ceiling_material)]);
    add_mesh_node(&mut b, "maze", building);
    let lamp_mesh = lamps.add_to(&mut b);
    add_mesh_node(&mut b, "lamps", lamp_mesh);

    // "main": in the middle room, against the wall opposite one of its doorways, looking
    // through it, so the neighbouring room is in view.
    let m = n / 2;
    let s = MAZE_ROOM_SIZE;
    let centre = v((m as f32 + 0.5) * s, 0.0, (m as f32 + 0.5) * s);
    let (door, outward) = [
        (doors.east[m * n + m].map(|d| v((m + 1) as f32 * s, 0.0, m as f32 * s + d)), Vec3::X),
        (doors.north[m * n + m].map(|d| v(m as f32 * s + d, 0.0, (m + 1) as f32 * s)), Vec3::Z),
        (doors.east[m * n + m - 1].map(|d| v(m as f32 * s, 0.0, m as f32 * s + d)), -Vec3::X),
        (doors.north[(m - 1) * n + m].map(|d| v(m as f32 * s + d, 0.0, m as f32 * s)), -Vec3::Z),
    ]
    .into_iter()
    .find_map(|(door, outward)| door.map(|d| (d, outward)))
    .expect("a spanning tree reaches every room");
    let eye = centre - outward * (0.5 * s - 0.3) + v(0.0, 0.55, 0.0);
    add_look_at_camera(&mut b, "main", eye, door + v(0.0, 0.45, 0.0), 1.0);
    b
}

// ---------------------------------------------------------------------------------------
// street: an open city block grid with many lights of very different power

/// City blocks across (x) and along (z) the streets, a block's side and a street's width, in
/// metres.
const STREET_BLOCKS_X: usize = 4;
const STREET_BLOCKS_Z: usize = 6;
const STREET_BLOCK: f32 = 40.0;
const STREET_WIDTH: f32 = 16.0;
const STREET_PITCH: f32 = STREET_BLOCK + STREET_WIDTH;
const STREET_CURB: f32 = 0.15;
const STREET_STOREY: f32 = 3.2;

/// Lit windows: four kinds of light behind the glass, at strengths spanning more than four
/// decades (a TV in a dark room to a shop window), so that power alone is a poor guide to which
/// light matters.
const WINDOW_COLOURS: &[(&str, [f32; 3])] = &[
    ("incandescent", [1.0, 0.7, 0.4]),
    ("neutral", [1.0, 0.92, 0.8]),
    ("fluorescent", [0.85, 0.95, 1.0]),
    ("tv", [0.35, 0.5, 1.0]),
];
const WINDOW_STRENGTHS: &[f32] = &[0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0];
const LAMP_COLOURS: &[(&str, [f32; 3])] = &[("sodium", [1.0, 0.62, 0.25]), ("led", [0.9, 0.95, 1.0])];
const LAMP_STRENGTHS: &[f32] = &[400.0];
const SIGN_COLOURS: &[(&str, [f32; 3])] = &[
    ("red", [1.0, 0.1, 0.15]),
    ("green", [0.2, 1.0, 0.3]),
    ("blue", [0.2, 0.4, 1.0]),
    ("magenta", [1.0, 0.2, 0.9]),
    ("yellow", [1.0, 0.85, 0.1]),
];
const SIGN_STRENGTHS: &[f32] = &[30.0];

/// The outward normals of a box's four walls.
const FACADES: [Vec3; 4] = [Vec3::X, Vec3::NEG_X, Vec3::Z, Vec3::NEG_Z];

/// The corner of block (bx, bz) with the smallest coordinates, on the ground.
fn block_origin(bx: usize, bz: usize) -> Vec3 {
    Vec3::new(STREET_WIDTH + bx as f32 * STREET_PITCH, 0.0, STREET_WIDTH + bz as f32 * STREET_PITCH)
}

/// Four buildings per block, one per quarter, each set back 1–3 m from its quarter's edges,
/// 3–10 storeys high with an occasional tower of up to 25: boxes `(min, max)`.
fn street_buildings(c: &mut Choices) -> Vec<(Vec3, Vec3)> {
    let quarter = 0.5 * STREET_BLOCK;
    let mut buildings = Vec::new();
    for bz in 0..STREET_BLOCKS_Z {
        for bx in 0..STREET_BLOCKS_X {
            for q in 0..4 {
                let o =
                    block_origin(bx, bz) + Vec3::new((q % 2) as f32 * quarter, STREET_CURB, (q / 2) as f32 * quarter);
                let lo = o + Vec3::new(c.range(1.0, 3.0), 0.0, c.range(1.0, 3.0));
                let mut storeys = 3 + c.below(8);
                if c.chance(0.15) {
                    storeys += 6 + c.below(10);
                }
                let height = storeys as f32 * STREET_STOREY + 0.8; // + a parapet
                let hi = o + Vec3::new(quarter - c.range(1.0, 3.0), height, quarter - c.range(1.0, 3.0));
                buildings.push((lo, hi));
            }
        }
    }
    buildings
}

/// The face of box `(lo, hi)` with outward normal `n`: its centre and its width along the face.
fn facade(lo: Vec3, hi: Vec3, n: Vec3) -> (Vec3, f32) {
    let half = 0.5 * (hi - lo);
    let centre = 0.5 * (lo + hi) + n * half;
    let width = 2.0 * half.dot(Vec3::Y.cross(n).abs());
    (Vec3::new(centre.x, lo.y, centre.z), width)
}

/// A grid of window slots on every facade, one per storey and ~3 m of width; 40% of the slots
/// are lit (60% of the wider, taller shop windows on the ground floor). Lit windows are quads
/// 5 cm in front of the wall.
fn street_windows(buildings: &[(Vec3, Vec3)], c: &mut Choices) -> EmitterPalette {
    let mut windows = EmitterPalette::new("window", WINDOW_COLOURS, WINDOW_STRENGTHS);
    for &(lo, hi) in buildings {
        let storeys = ((hi.y - lo.y) / STREET_STOREY) as usize;
        for n in FACADES {
            let (base, width) = facade(lo, hi, n);
            let tangent = Vec3::Y.cross(n);
            let columns = (((width - 2.0) / 3.0) as usize).max(1);
            let spacing = width / columns as f32;
            for storey in 0..storeys {
                let shop = storey == 0;
                let (w, h, sill, p) =
                    if shop { ((spacing - 0.6).min(2.8), 2.2, 0.4, 0.6) } else { (1.4, 1.6, 0.9, 0.4) };
                for col in 0..columns {
                    if !c.chance(p) {
                        continue;
                    }
                    let along = (col as f32 + 0.5) * spacing - 0.5 * width;
                    let y = storey as f32 * STREET_STOREY + sill + 0.5 * h;
                    let centre = base + tangent * along + Vec3::new(0.0, y, 0.0) + n * 0.05;
                    windows.add_random(c, &facade_rect(centre, n, w, h));
                }
            }
        }
    }
    windows
}

/// Street lamps 1 m outside each block's edge, three per side: a pole, an arm's worth out over
/// the street a housing, and under it a bright down-facing 0.6 m square.
fn street_lamps(c: &mut Choices) -> (MeshData, EmitterPalette) {
    let mut poles = MeshData::default();
    let mut heads = EmitterPalette::new("street lamp", LAMP_COLOURS, LAMP_STRENGTHS);
    let height = 6.0;
    for bz in 0..STREET_BLOCKS_Z {
        for bx in 0..STREET_BLOCKS_X {
            let centre = block_origin(bx, bz) + Vec3::new(0.5, 0.0, 0.5) * STREET_BLOCK;
            for n in FACADES {
                let tangent = Vec3::Y.cross(n);
                for k in [-1.0, 0.0, 1.0] {
                    let foot = centre + n * (0.5 * STREET_BLOCK + 1.0) + tangent * (10.0 * k);
                    let pole = Vec3::new(0.08, 0.0, 0.08);
                    poles.append(&MeshData::cuboid(foot - pole, foot + pole + Vec3::Y * height).without_uvs());
                    let head = foot + n * 1.0 + Vec3::Y * height;
                    let housing = Vec3::new(0.35, 0.0, 0.35);
                    poles.append(&MeshData::cuboid(head - housing, head + housing + Vec3::Y * 0.15).without_uvs());
                    let light = down_facing_square(head - Vec3::Y * 0.01, 0.3);
                    heads.add_random(c, &light);
                }
            }
        }
    }
    (poles, heads)
}

/// Ten large, bright signs over shop fronts, on distinct facades.
fn street_signs(buildings: &[(Vec3, Vec3)], c: &mut Choices) -> EmitterPalette {
    let mut signs = EmitterPalette::new("sign", SIGN_COLOURS, SIGN_STRENGTHS);
    let mut used = Vec::new();
    while used.len() < 10 {
        let (b, f) = (c.below(buildings.len()), c.below(4));
        if used.contains(&(b, f)) {
            continue;
        }
        used.push((b, f));
        let (lo, hi) = buildings[b];
        let n = FACADES[f];
        let (base, _) = facade(lo, hi, n);
        // Above the shop windows, 15 cm out: in front of any first-floor window.
        let centre = base + Vec3::new(0.0, STREET_STOREY + 0.3, 0.0) + n * 0.15;
        signs.add_random(c, &facade_rect(centre, n, 6.0, 1.6));
    }
    signs
}

/// A small city: 4 × 6 blocks of four buildings each between 16 m streets, ~7,000 lit windows
/// (two triangles each), ~300 street lamps and ten signs. Open (much is visible from the street)
/// and with light powers spanning four decades: the case where power-proportional sampling
/// should already do well and a guide must not do worse.
fn street() -> GltfBuilder {
    let mut c = Choices::new(0x7374_7265_6574); // "street"
    let buildings = street_buildings(&mut c);
    let windows = street_windows(&buildings, &mut c);
    let (poles, lamps) = street_lamps(&mut c);
    let signs = street_signs(&buildings, &mut c);

    let mut b = GltfBuilder::new();
    let asphalt = b.add_material(&MaterialDesc::diffuse("asphalt", [0.08, 0.08, 0.09]));
    let pavement = b.add_material(&MaterialDesc::diffuse("pavement", [0.35, 0.34, 0.32]));
    let metal = b.add_material(&MaterialDesc::diffuse("lamp post", [0.2, 0.2, 0.2]));
    let facade_colours = [
        ("brick", [0.45, 0.22, 0.15]),
        ("concrete", [0.5, 0.5, 0.48]),
        ("sandstone", [0.62, 0.52, 0.38]),
        ("slate", [0.25, 0.27, 0.3]),
    ];
    let mut facade_meshes = vec![MeshData::default(); facade_colours.len()];
    for &(lo, hi) in &buildings {
        facade_meshes[c.below(facade_colours.len())].append(&MeshData::cuboid(lo, hi).without_uvs());
    }
    let mut kerbs = MeshData::default();
    for bz in 0..STREET_BLOCKS_Z {
        for bx in 0..STREET_BLOCKS_X {
            let o = block_origin(bx, bz);
            let top = Vec3::new(STREET_BLOCK, STREET_CURB, STREET_BLOCK);
            kerbs.append(&MeshData::cuboid(o, o + top).without_uvs());
        }
    }
    let (x_end, z_end) =
        (STREET_WIDTH + STREET_BLOCKS_X as f32 * STREET_PITCH, STREET_WIDTH + STREET_BLOCKS_Z as f32 * STREET_PITCH);
    let v = Vec3::new;
    let ground = MeshData::quad([
        v(-50.0, 0.0, -50.0),
        v(-50.0, 0.0, z_end + 50.0),
        v(x_end + 50.0, 0.0, z_end + 50.0),
        v(x_end + 50.0, 0.0, -50.0),
    ])
    .without_uvs();

    let facade_materials: Vec<usize> =
        facade_colours.iter().map(|&(name, rgb)| b.add_material(&MaterialDesc::diffuse(name, rgb))).collect();
    let part = |data, material| PrimitiveDesc { data, material: Some(material), topology: Topology::Triangles };
    let mut city = vec![part(&ground, asphalt), part(&kerbs, pavement), part(&poles, metal)];
    for (data, &material) in facade_meshes.iter().zip(&facade_materials) {
        if !data.positions.is_empty() {
            city.push(part(data, material));
        }
    }
    let city_mesh = b.add_mesh("city", &city);
    add_mesh_node(&mut b, "city", city_mesh);
    for (name, palette) in [("windows", windows), ("street lamps", lamps), ("signs", signs)] {
        let mesh = palette.add_to(&mut b);
        add_mesh_node(&mut b, name, mesh);
    }

    // "main": eye height in the middle of the third street along z, near its end, looking down
    // it (slightly up, towards the lit facades).
    let x = 2.0 * STREET_PITCH + 0.5 * STREET_WIDTH;
    let eye = v(x, 1.7, z_end - 4.0);
    add_look_at_camera(&mut b, "main", eye, v(x + 3.0, 8.0, 0.0), 0.9);
    b
}

// ---------------------------------------------------------------------------------------
// punctual: point and spot lights only

/// (name, position, colour, intensity) of the point lights: a ring at varied heights.
const POINT_LIGHTS: &[(&str, [f32; 3], [f32; 3], f32)] = &[
    ("point warm", [4.5, 1.0, 0.0], [1.0, 0.75, 0.5], 6.0),
    ("point red", [3.2, 2.2, 3.2], [1.0, 0.2, 0.15], 4.0),
    ("point white", [0.0, 3.0, 4.5], [1.0, 1.0, 1.0], 10.0),
    ("point green", [-3.2, 1.5, 3.2], [0.3, 1.0, 0.35], 3.0),
    ("point cyan", [-4.5, 0.6, 0.0], [0.3, 0.9, 1.0], 2.0),
    ("point blue", [-3.2, 2.6, -3.2], [0.25, 0.35, 1.0], 8.0),
    ("point amber", [0.0, 1.2, -4.5], [1.0, 0.6, 0.1], 5.0),
    ("point violet", [3.2, 3.2, -3.2], [0.7, 0.3, 1.0], 12.0),
];

/// (name, position, target, colour, intensity, inner, outer cone half-angle): ceiling spots
/// aimed at the floor and wall spots aimed across the room; every other one with inner = 0,
/// the smoothest falloff, the rest with sharper edges.
type SpotSpec = (&'static str, [f32; 3], [f32; 3], [f32; 3], f32, f32, f32);
const SPOT_LIGHTS: &[SpotSpec] = &[
    ("spot floor nw", [-4.0, 3.9, -4.0], [-4.5, 0.0, -3.0], [1.0, 0.9, 0.8], 30.0, 0.0, 0.35),
    ("spot floor n", [0.0, 3.9, -4.0], [0.5, 0.0, -4.5], [1.0, 0.5, 0.2], 20.0, 0.4, 0.5),
    ("spot floor ne", [4.0, 3.9, -4.0], [4.5, 0.0, -4.8], [0.4, 1.0, 0.5], 25.0, 0.0, 0.6),
    ("spot floor sw", [-4.0, 3.9, 4.0], [-3.0, 0.0, 4.5], [0.5, 0.6, 1.0], 40.0, 0.2, 0.25),
    ("spot floor centre", [0.0, 3.9, 0.0], [0.2, 0.0, 0.3], [1.0, 1.0, 1.0], 15.0, 0.0, 0.8),
    ("spot floor se", [4.0, 3.9, 4.0], [3.5, 0.0, 3.0], [1.0, 0.3, 0.8], 25.0, 0.3, 0.45),
    ("spot west wall", [-5.9, 2.5, 0.0], [6.0, 1.5, 1.0], [1.0, 0.8, 0.3], 60.0, 0.2, 0.25),
    ("spot east wall", [5.9, 2.5, -2.0], [-6.0, 1.0, -2.5], [0.3, 0.8, 1.0], 50.0, 0.0, 0.3),
    ("spot back wall", [0.0, 3.0, 5.9], [0.0, 2.0, -6.0], [1.0, 1.0, 0.9], 80.0, 0.15, 0.2),
    ("spot grazing", [2.0, 1.0, -5.9], [1.0, 0.0, 0.0], [0.9, 0.2, 0.2], 20.0, 0.0, 0.6),
];

/// A closed 12 × 4 × 12 m hall with four pillars and three crates, lit only by
/// KHR_lights_punctual lights: 8 points and 10 spots. Nothing emits. Tests the units of point and
/// spot intensity, the spot cone falloff (smooth with inner = 0, sharper otherwise) and delta
/// lights in the samplers.
fn punctual() -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let plaster = b.add_material(&MaterialDesc::diffuse("plaster", [0.75, 0.73, 0.7]));
    let tiles = b.add_material(&MaterialDesc::diffuse("floor", [0.5, 0.5, 0.52]));
    let stone = b.add_material(&MaterialDesc::diffuse("stone", [0.6, 0.55, 0.5]));
    let wood = b.add_material(&MaterialDesc::diffuse("crate", [0.55, 0.4, 0.25]));

    let v = Vec3::new;
    let [east, west, ceiling, floor, south, north] =
        MeshData::room(v(-6.0, 0.0, -6.0), v(6.0, 4.0, 6.0)).map(MeshData::without_uvs);
    let mut walls = MeshData::default();
    for face in [&east, &west, &ceiling, &south, &north] {
        walls.append(face);
    }
    let mut pillars = MeshData::default();
    for (x, z) in [(-3.0, -3.0), (3.0, -3.0), (-3.0, 3.0), (3.0, 3.0)] {
        pillars.append(&MeshData::cuboid(v(x - 0.3, 0.0, z - 0.3), v(x + 0.3, 4.0, z + 0.3)).without_uvs());
    }
    let mut crates = MeshData::default();
    for (lo, hi) in [
        (v(-1.5, 0.0, -1.0), v(-0.5, 1.0, 0.0)),
        (v(1.0, 0.0, 1.2), v(2.2, 0.6, 2.0)),
        (v(-4.8, 0.0, -0.8), v(-4.0, 1.6, 0.6)),
    ] {
        crates.append(&MeshData::cuboid(lo, hi).without_uvs());
    }
    let part = |data, material| PrimitiveDesc { data, material: Some(material), topology: Topology::Triangles };
    let hall =
        b.add_mesh("hall", &[part(&walls, plaster), part(&floor, tiles), part(&pillars, stone), part(&crates, wood)]);
    add_mesh_node(&mut b, "hall", hall);

    for &(name, position, color, intensity) in POINT_LIGHTS {
        let light = b.add_light(&LightDesc { name: name.into(), kind: LightKind::Point, color, intensity });
        b.add_node(&NodeDesc { light: Some(light), translation: position.into(), ..NodeDesc::new(name) });
    }
    for &(name, position, target, color, intensity, inner_cone, outer_cone) in SPOT_LIGHTS {
        let light = b.add_light(&LightDesc {
            name: name.into(),
            kind: LightKind::Spot { inner_cone, outer_cone },
            color,
            intensity,
        });
        b.add_node(&NodeDesc {
            light: Some(light),
            translation: position.into(),
            rotation: look_rotation(Vec3::from(target) - Vec3::from(position)),
            ..NodeDesc::new(name)
        });
    }
    add_look_at_camera(&mut b, "main", v(0.0, 1.7, 5.5), v(0.0, 1.2, -3.0), 1.0);
    b
}

// ---------------------------------------------------------------------------------------
// textured: texture sampling

/// `img` as PNG bytes. Compression and filter are fixed so that the bytes (and the committed
/// file) depend only on the pixels and the pinned encoder.
fn png(img: &image::RgbImage) -> Vec<u8> {
    let mut bytes = Vec::new();
    PngEncoder::new_with_quality(&mut bytes, CompressionType::Best, FilterType::NoFilter)
        .write_image(img.as_raw(), img.width(), img.height(), image::ExtendedColorType::Rgb8)
        .expect("encoding a PNG into memory cannot fail");
    bytes
}

/// 64 × 64 checkerboard of 8-pixel squares, off-white and sRGB 128 (linear 0.216, so a missing
/// sRGB decode shows as a too-bright floor), with a terracotta line along two edges that marks
/// where each repetition of the tile begins.
fn checker_png() -> Vec<u8> {
    png(&image::RgbImage::from_fn(64, 64, |x, y| {
        if x == 0 || y == 0 {
            image::Rgb([190, 80, 50])
        } else if (x / 8 + y / 8) % 2 == 0 {
            image::Rgb([235, 232, 225])
        } else {
            image::Rgb([128, 128, 128])
        }
    }))
}

/// 8 × 8 pixel art for nearest filtering: a dark blue frame (which CLAMP_TO_EDGE smears past
/// the picture's edge) around diagonal bands of three colours.
fn pixel_art_png() -> Vec<u8> {
    let bands = [[230, 60, 40], [250, 200, 40], [40, 170, 90]];
    png(&image::RgbImage::from_fn(8, 8, |x, y| {
        if x == 0 || y == 0 || x == 7 || y == 7 {
            image::Rgb([20, 40, 120])
        } else {
            image::Rgb(bands[((x + y) % 3) as usize])
        }
    }))
}

/// 32 × 32 emission pattern for a light panel: 4 × 4 cells of warm-to-cool light with dark
/// gaps, like a diffuser grid, so the panel's emission varies across it.
fn panel_png() -> Vec<u8> {
    png(&image::RgbImage::from_fn(32, 32, |x, y| {
        if x % 8 == 0 || y % 8 == 0 {
            image::Rgb([10, 10, 10])
        } else {
            image::Rgb([255, (200 + x) as u8, (140 + 3 * y) as u8])
        }
    }))
}

/// A room open towards the camera, like the Cornell box: a checkerboard floor (REPEAT, six
/// tiles per side, linear filtering), a pixel-art poster (NEAREST, CLAMP_TO_EDGE, texture
/// coordinates reaching past the picture), a checkered box, and on the ceiling an area light
/// whose emission is emissiveFactor × strength × an emissive texture. Tests texture
/// sampling, sRGB decoding, wrap modes and textured emission.
fn textured() -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let checker = b.add_texture_png(&checker_png(), SamplerDesc::default());
    let pixel_art = b.add_texture_png(
        &pixel_art_png(),
        SamplerDesc { nearest: true, wrap_s: SamplerDesc::CLAMP_TO_EDGE, wrap_t: SamplerDesc::CLAMP_TO_EDGE },
    );
    let panel = b.add_texture_png(
        &panel_png(),
        SamplerDesc { nearest: false, wrap_s: SamplerDesc::CLAMP_TO_EDGE, wrap_t: SamplerDesc::CLAMP_TO_EDGE },
    );
    let floor_material = b.add_material(&MaterialDesc {
        base_color_texture: Some(checker),
        roughness: 0.8,
        ..MaterialDesc::diffuse("checker floor", [1.0, 1.0, 1.0])
    });
    let box_material = b.add_material(&MaterialDesc {
        base_color_texture: Some(checker),
        ..MaterialDesc::diffuse("checker box", [0.9, 0.95, 1.0])
    });
    let poster_material = b.add_material(&MaterialDesc {
        base_color_texture: Some(pixel_art),
        ..MaterialDesc::diffuse("poster", [1.0, 1.0, 1.0])
    });
    let white = b.add_material(&MaterialDesc::diffuse("white", [0.73, 0.72, 0.7]));
    let red = b.add_material(&MaterialDesc::diffuse("red", [0.6, 0.08, 0.06]));
    let green = b.add_material(&MaterialDesc::diffuse("green", [0.12, 0.45, 0.1]));
    let panel_material = b.add_material(&MaterialDesc {
        emissive_texture: Some(panel),
        ..MaterialDesc::emitter("light panel", [1.0, 0.95, 0.9], 8.0)
    });

    let v = Vec3::new;
    let [right, left, ceiling, floor, _front, back] = MeshData::room(v(-3.0, 0.0, -3.0), v(3.0, 3.0, 3.0));
    let floor = floor.with_uv_transform([6.0, 6.0], [0.0, 0.0]);
    let mut whites = ceiling.without_uvs();
    whites.append(&back.without_uvs());
    // 2.4 × 1.6 m on the back wall, 1 cm in front; texture coordinates from -0.25 to 1.25.
    let poster = MeshData::quad([v(-1.2, 0.8, -2.99), v(1.2, 0.8, -2.99), v(1.2, 2.4, -2.99), v(-1.2, 2.4, -2.99)])
        .with_uv_transform([1.5, 1.5], [-0.25, -0.25]);
    let cube = MeshData::cuboid(v(0.6, 0.0, -0.4), v(1.6, 1.0, 0.6));
    let part = |data, material| PrimitiveDesc { data, material: Some(material), topology: Topology::Triangles };
    let room = b.add_mesh(
        "room",
        &[
            part(&floor, floor_material),
            part(&whites, white),
            part(&left.without_uvs(), red),
            part(&right.without_uvs(), green),
            part(&poster, poster_material),
            part(&cube, box_material),
        ],
    );
    add_mesh_node(&mut b, "room", room);
    // 1.6 m square just below the ceiling, facing down, with texture coordinates over it.
    let (lo, hi, y) = (-0.8, 0.8, 2.99);
    let light = MeshData::quad([v(lo, y, lo), v(hi, y, lo), v(hi, y, hi), v(lo, y, hi)]);
    let light_mesh = b.add_simple_mesh("light panel", &light, Some(panel_material));
    add_mesh_node(&mut b, "light panel", light_mesh);
    add_look_at_camera(&mut b, "main", v(0.0, 1.5, 7.5), v(0.0, 1.3, 0.0), 0.75);
    b
}
