//! A small glTF 2.0 writer (meshes, materials, textures, lights, cameras, nodes) for the built-in
//! scenes and the tests. Numbers are written in their shortest round-trip form and object keys
//! sorted, so the same calls give the same bytes on every platform.

use base64::Engine as _;
use glam::{Quat, Vec3};
use serde_json::{json, Map, Value};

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
