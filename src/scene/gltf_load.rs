//! glTF 2.0 → [`Scene`]: the default scene's node hierarchy flattened into world-space
//! triangles, with materials, textures, KHR_lights_punctual lights and perspective cameras.
//!
//! The `gltf` crate parses and validates the JSON; buffers and images are resolved here
//! rather than by `gltf::import_*` because its importer refuses data-URI images when no
//! base directory is given, pads a buffer before comparing it with `byteLength` (so a
//! slightly truncated `.bin` passes), and its errors do not say which file or buffer failed.
//! Everything the accessor readers index is bounds-checked first, and the whole load runs
//! under `catch_unwind` as a last guard: no input may panic the renderer.

use std::panic::{self, AssertUnwindSafe};
use std::path::{Path, PathBuf};

use base64::engine::{DecodePaddingMode, GeneralPurpose, GeneralPurposeConfig};
use base64::Engine as _;
use glam::{Mat3, Mat4, Vec2, Vec3};
use gltf::accessor::{DataType, Dimensions};
use gltf::json::mesh::Semantic as JsonSemantic;
use gltf::json::validation::Checked;
use gltf::mesh::{Mode, Semantic};

use super::{Camera, Material, PunctualKind, PunctualLight, Sampler, Scene, Texture, Triangle, Vertex, Wrap};

/// Why a glTF file could not be turned into a [`Scene`]. Each message names the file
/// (or "in-memory glTF") and the object at fault.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("{file}: cannot read {what}: {source}")]
    Io {
        file: String,
        /// "the file", or the external buffer / image and its resolved path.
        what: String,
        #[source]
        source: std::io::Error,
    },

    /// JSON / GLB parse errors and glTF validation errors (bad indices, missing required
    /// properties, unsupported required extensions, …), as reported by the `gltf` crate.
    #[error("{file}: cannot load glTF: {source}")]
    Gltf {
        file: String,
        #[source]
        source: gltf::Error,
    },

    #[error("{file}: buffer {buffer} holds {actual} bytes, fewer than its byteLength {declared}")]
    TruncatedBuffer { file: String, buffer: usize, declared: usize, actual: usize },

    #[error("{file}: buffer view {view} spans bytes {start}..{end}, beyond buffer {buffer} of {buffer_len} bytes")]
    ViewOutOfBounds { file: String, view: usize, buffer: usize, start: usize, end: usize, buffer_len: usize },

    #[error("{file}: accessor {accessor}: {reason}")]
    InvalidAccessor { file: String, accessor: usize, reason: String },

    #[error("{file}: mesh {mesh} primitive {primitive} has no POSITION attribute")]
    MissingPosition { file: String, mesh: String, primitive: usize },

    #[error("{file}: mesh {mesh} primitive {primitive}: vertex index {index} is out of range (the primitive has {vertex_count} vertices)")]
    IndexOutOfRange { file: String, mesh: String, primitive: usize, index: u32, vertex_count: usize },

    #[error("{file}: mesh {mesh} primitive {primitive}: vertex {vertex} has the non-finite world position {position}")]
    NonFinitePosition { file: String, mesh: String, primitive: usize, vertex: usize, position: Vec3 },

    #[error("{file}: {what} refers to the external URI \"{uri}\", but the glTF was loaded from memory without a base directory (only data URIs and the GLB BIN chunk can be used)")]
    ExternalUri { file: String, what: String, uri: String },

    #[error("{file}: {what} has an unusable URI \"{uri}\": {reason}")]
    BadUri { file: String, what: String, uri: String, reason: String },

    #[error("{file}: image {image}: {reason}")]
    Image { file: String, image: String, reason: String },

    #[error("{file}: material \"{material}\" has the emission {emission} (emissiveFactor × emissive strength): emitted radiance must be finite and not negative")]
    BadEmission { file: String, material: String, emission: Vec3 },

    #[error("{file}: light \"{light}\" has the intensity {intensity} (colour × intensity): it must be finite and not negative")]
    BadLight { file: String, light: String, intensity: Vec3 },

    #[error("{file}: invalid node hierarchy: {reason}")]
    BadHierarchy { file: String, reason: String },

    #[error("{file}: the scene contains no triangles{}", skipped_note(.warnings))]
    NoTriangles { file: String, warnings: Vec<String> },

    #[error("no camera named \"{name}\"; {}", camera_list(.available))]
    NoSuchCamera { name: String, available: Vec<String> },

    #[error("{file}: the glTF reader panicked (malformed input): {message}")]
    Panic { file: String, message: String },
}

fn skipped_note(warnings: &[String]) -> String {
    if warnings.is_empty() {
        String::new()
    } else {
        format!(" (skipped: {})", warnings.join("; "))
    }
}

fn camera_list(available: &[String]) -> String {
    if available.is_empty() {
        "the scene has no cameras".into()
    } else {
        let quoted: Vec<String> = available.iter().map(|n| format!("\"{n}\"")).collect();
        format!("available: {}", quoted.join(", "))
    }
}

type Result<T> = std::result::Result<T, SceneError>;

/// Loads a `.gltf` (with external `.bin` / images resolved next to it, or data URIs) or
/// a `.glb` file.
pub fn load_gltf(path: &Path) -> Result<Scene> {
    let file = path.display().to_string();
    let bytes =
        std::fs::read(path).map_err(|source| SceneError::Io { file: file.clone(), what: "the file".into(), source })?;
    let base = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    load_guarded(&bytes, Some(base), file)
}

/// Loads glTF or GLB bytes. `base` resolves relative URIs; with `None` only data URIs and
/// the GLB BIN chunk are allowed and an external URI is a [`SceneError::ExternalUri`].
pub fn load_gltf_slice(bytes: &[u8], base: Option<&Path>) -> Result<Scene> {
    let file = match base {
        Some(b) => format!("in-memory glTF (base {})", b.display()),
        None => "in-memory glTF".to_string(),
    };
    load_guarded(bytes, base, file)
}

fn load_guarded(bytes: &[u8], base: Option<&Path>, file: String) -> Result<Scene> {
    // The checks below should make a panic impossible; this turns any we missed into an
    // error naming the file instead of taking the renderer down.
    panic::catch_unwind(AssertUnwindSafe(|| load(bytes, base, &file))).unwrap_or_else(|payload| {
        let message = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        Err(SceneError::Panic { file, message })
    })
}

fn load(bytes: &[u8], base: Option<&Path>, file: &str) -> Result<Scene> {
    let gltf_err = |source| SceneError::Gltf { file: file.to_string(), source };
    let gltf::Gltf { document, blob } = gltf::Gltf::from_slice_without_validation(bytes).map_err(gltf_err)?;
    check_before_validation(&document, file)?;
    let document = gltf::Document::from_json(document.into_json()).map_err(gltf_err)?;
    check_after_validation(&document, file)?;

    let buffers = load_buffers(&document, blob, base, file)?;
    check_views(&document, file)?;
    check_accessors(&document, file)?;

    let mut loader = Loader {
        file,
        doc: &document,
        buffers: &buffers,
        base,
        scene: Scene::default(),
        default_material: None,
        textures: vec![None; document.textures().len()],
        images: vec![None; document.images().len()],
    };
    loader.warn_of_ignored_extensions();
    loader.load_materials()?;
    loader.walk_nodes()?;
    loader.finish()
}

/// The extensions this loader renders; an extension the file only uses (a required one it does
/// not know is an error of the glTF crate's) is ignored, and the load says which.
const RENDERED_EXTENSIONS: [&str; 2] = ["KHR_lights_punctual", "KHR_materials_emissive_strength"];

/// Display name of a mesh for messages: `"Name" (#3)` or `#3`.
fn mesh_label(mesh: &gltf::Mesh) -> String {
    match mesh.name() {
        Some(name) => format!("\"{name}\" (#{})", mesh.index()),
        None => format!("#{}", mesh.index()),
    }
}

/// A problem in the JSON reported like the gltf crate's own validation errors.
fn json_error(file: &str, path: gltf::json::Path, error: gltf::json::validation::Error) -> SceneError {
    SceneError::Gltf { file: file.to_string(), source: gltf::Error::Validation(vec![(path, error)]) }
}

/// Checks the JSON alone, before the gltf crate's validation: a missing POSITION gets
/// an error naming the mesh (validation would give only a JSON path), and validation
/// itself indexes the POSITION accessor unchecked.
fn check_before_validation(doc: &gltf::Document, file: &str) -> Result<()> {
    let root = doc.as_json();
    let position = Checked::Valid(JsonSemantic::Positions);
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            let Some(accessor) = prim.attributes.get(&position) else {
                let label = match &mesh.name {
                    Some(name) => format!("\"{name}\" (#{m})"),
                    None => format!("#{m}"),
                };
                return Err(SceneError::MissingPosition { file: file.to_string(), mesh: label, primitive: p });
            };
            if accessor.value() >= root.accessors.len() {
                let path = gltf::json::Path::new()
                    .field("meshes")
                    .index(m)
                    .field("primitives")
                    .index(p)
                    .field("attributes")
                    .key("POSITION");
                return Err(json_error(file, path, gltf::json::validation::Error::IndexOutOfBounds));
            }
        }
    }
    Ok(())
}

/// Checks validation leaves out but the gltf crate's accessors unwrap.
fn check_after_validation(doc: &gltf::Document, file: &str) -> Result<()> {
    use gltf::json::validation::Error::Missing;
    let root = doc.as_json();
    for (i, image) in root.images.iter().enumerate() {
        let path = gltf::json::Path::new().field("images").index(i);
        match (&image.buffer_view, &image.mime_type, &image.uri) {
            (Some(_), None, _) => return Err(json_error(file, path.field("mimeType"), Missing)),
            (None, _, None) => return Err(json_error(file, path.field("uri"), Missing)),
            _ => {}
        }
    }
    for (i, camera) in root.cameras.iter().enumerate() {
        let path = gltf::json::Path::new().field("cameras").index(i);
        match camera.type_ {
            Checked::Valid(gltf::json::camera::Type::Perspective) if camera.perspective.is_none() => {
                return Err(json_error(file, path.field("perspective"), Missing));
            }
            Checked::Valid(gltf::json::camera::Type::Orthographic) if camera.orthographic.is_none() => {
                return Err(json_error(file, path.field("orthographic"), Missing));
            }
            _ => {}
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Buffers and URIs

fn load_buffers(
    doc: &gltf::Document,
    mut blob: Option<Vec<u8>>,
    base: Option<&Path>,
    file: &str,
) -> Result<Vec<Vec<u8>>> {
    let mut buffers = Vec::with_capacity(doc.buffers().len());
    for buffer in doc.buffers() {
        let what = format!("buffer {}", buffer.index());
        let data = match buffer.source() {
            gltf::buffer::Source::Bin => blob
                .take()
                .ok_or_else(|| SceneError::Gltf { file: file.to_string(), source: gltf::Error::MissingBlob })?,
            gltf::buffer::Source::Uri(uri) => read_uri(uri, base, file, &what)?,
        };
        if data.len() < buffer.length() {
            return Err(SceneError::TruncatedBuffer {
                file: file.to_string(),
                buffer: buffer.index(),
                declared: buffer.length(),
                actual: data.len(),
            });
        }
        buffers.push(data);
    }
    Ok(buffers)
}

/// Standard base64, tolerant of missing padding (some exporters drop it).
const BASE64: GeneralPurpose = GeneralPurpose::new(
    &base64::alphabet::STANDARD,
    GeneralPurposeConfig::new().with_decode_padding_mode(DecodePaddingMode::Indifferent),
);

/// Bytes behind a buffer or image URI: a base64 data URI, or a file relative to `base`.
fn read_uri(uri: &str, base: Option<&Path>, file: &str, what: &str) -> Result<Vec<u8>> {
    let bad_uri = |reason: String| SceneError::BadUri {
        file: file.to_string(),
        what: what.to_string(),
        uri: uri.to_string(),
        reason,
    };
    if let Some(rest) = uri.strip_prefix("data:") {
        return decode_data_uri(rest).map_err(bad_uri);
    }
    let relative = external_path(uri).map_err(bad_uri)?;
    let Some(base) = base else {
        return Err(SceneError::ExternalUri { file: file.to_string(), what: what.to_string(), uri: uri.to_string() });
    };
    let path = base.join(relative);
    std::fs::read(&path).map_err(|source| SceneError::Io {
        file: file.to_string(),
        what: format!("{what} ({})", path.display()),
        source,
    })
}

fn decode_data_uri(rest: &str) -> std::result::Result<Vec<u8>, String> {
    let (header, payload) = rest.split_once(',').ok_or("data URI without ','")?;
    if !header.ends_with(";base64") {
        return Err("only base64 data URIs are supported".into());
    }
    BASE64.decode(payload.trim()).map_err(|e| format!("bad base64: {e}"))
}

/// The file path a non-data URI names: relative (percent-decoded) or `file:`.
fn external_path(uri: &str) -> std::result::Result<PathBuf, String> {
    if let Some(rest) = uri.strip_prefix("file://").or_else(|| uri.strip_prefix("file:")) {
        return Ok(PathBuf::from(percent_decode(rest)));
    }
    // RFC 3986 scheme: letters, digits, '+', '-', '.' before the first ':'.
    if let Some((scheme, _)) = uri.split_once(':') {
        let is_scheme = !scheme.is_empty() && scheme.chars().all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c));
        if is_scheme {
            return Err(format!("unsupported URI scheme \"{scheme}:\""));
        }
    }
    Ok(PathBuf::from(percent_decode(uri)))
}

fn percent_decode(s: &str) -> String {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = bytes.get(i + 1..i + 3).and_then(|h| std::str::from_utf8(h).ok());
        match (bytes[i], hex.and_then(|h| u8::from_str_radix(h, 16).ok())) {
            (b'%', Some(byte)) => {
                out.push(byte);
                i += 3;
            }
            (b, _) => {
                out.push(b);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

// ---------------------------------------------------------------------------------------
// Bounds checks: the gltf crate's readers slice and index without checking everything.

fn check_views(doc: &gltf::Document, file: &str) -> Result<()> {
    for view in doc.views() {
        let buffer_len = view.buffer().length();
        let start = view.offset();
        let end = start.checked_add(view.length());
        if end.is_none_or(|end| end > buffer_len) {
            return Err(SceneError::ViewOutOfBounds {
                file: file.to_string(),
                view: view.index(),
                buffer: view.buffer().index(),
                start,
                end: end.unwrap_or(usize::MAX),
                buffer_len,
            });
        }
    }
    Ok(())
}

fn check_accessors(doc: &gltf::Document, file: &str) -> Result<()> {
    for accessor in doc.accessors() {
        let invalid =
            |reason: String| SceneError::InvalidAccessor { file: file.to_string(), accessor: accessor.index(), reason };
        let size = accessor.size();
        if accessor.count() == 0 {
            return Err(invalid("count is 0".into()));
        }
        match accessor.view() {
            Some(view) => check_fits(&view, accessor.offset(), accessor.count(), size)
                .map_err(|r| invalid(format!("data {r}")))?,
            // Without a view nothing bounds `count` by the file's size; a huge one would
            // abort on allocation, which catch_unwind cannot catch.
            None if accessor.count() > MAX_SPARSE_ONLY_COUNT => {
                return Err(invalid(format!(
                    "count {} of an accessor without bufferView exceeds {MAX_SPARSE_ONLY_COUNT}",
                    accessor.count()
                )));
            }
            None => {}
        }
        if let Some(sparse) = accessor.sparse() {
            if sparse.count() == 0 || sparse.count() > accessor.count() {
                return Err(invalid(format!("sparse count {} is out of range", sparse.count())));
            }
            let indices = sparse.indices();
            check_fits(&indices.view(), indices.offset(), sparse.count(), indices.index_type().size())
                .map_err(|r| invalid(format!("sparse indices {r}")))?;
            let values = sparse.values();
            check_fits(&values.view(), values.offset(), sparse.count(), size)
                .map_err(|r| invalid(format!("sparse values {r}")))?;
        }
    }
    Ok(())
}

/// Largest element count accepted for an accessor whose data is all sparse.
const MAX_SPARSE_ONLY_COUNT: usize = 1 << 26;

/// `count` elements of `size` bytes at `offset`, `byteStride` apart, must lie in `view`.
fn check_fits(view: &gltf::buffer::View, offset: usize, count: usize, size: usize) -> std::result::Result<(), String> {
    let stride = view.stride().unwrap_or(size);
    if stride < size {
        return Err(format!(
            "byteStride {stride} of buffer view {} is smaller than the element size {size}",
            view.index()
        ));
    }
    let end = stride.checked_mul(count - 1).and_then(|n| n.checked_add(size)).and_then(|n| n.checked_add(offset));
    match end {
        Some(end) if end <= view.length() => Ok(()),
        _ => Err(format!(
            "({count} × {size} bytes from offset {offset}, stride {stride}) does not fit in buffer view {} of {} bytes",
            view.index(),
            view.length()
        )),
    }
}

// ---------------------------------------------------------------------------------------
// The scene walk

/// One primitive's vertex data in its mesh's local space.
struct PrimitiveData {
    positions: Vec<Vec3>,
    normals: Option<Vec<Vec3>>,
    uvs: Option<Vec<Vec2>>,
    /// Counter-clockwise triangles (strips and fans already converted).
    triangles: Vec<[u32; 3]>,
}

/// Which primitive is being read, for messages.
struct PrimitiveLabel {
    mesh: String,
    primitive: usize,
}

impl std::fmt::Display for PrimitiveLabel {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "mesh {} primitive {}", self.mesh, self.primitive)
    }
}

struct DecodedImage {
    width: u32,
    height: u32,
    rgba8: Vec<u8>,
}

struct Loader<'a> {
    file: &'a str,
    doc: &'a gltf::Document,
    buffers: &'a [Vec<u8>],
    base: Option<&'a Path>,
    scene: Scene,
    /// Index of the lazily appended `Material::default()`, for primitives without one.
    default_material: Option<u32>,
    /// glTF texture index → `scene.textures` index; only referenced textures are decoded.
    textures: Vec<Option<u32>>,
    /// Decoded glTF images, shared by textures that use the same image.
    images: Vec<Option<std::rc::Rc<DecodedImage>>>,
}

impl Loader<'_> {
    /// One warning naming the extensions the file uses that are not rendered (a texture transform,
    /// transmission, …): their effect is missing from the image.
    fn warn_of_ignored_extensions(&mut self) {
        let ignored: Vec<&str> = self.doc.extensions_used().filter(|e| !RENDERED_EXTENSIONS.contains(e)).collect();
        if !ignored.is_empty() {
            self.warn(format!("uses extensions that are not rendered, their effect left out: {}", ignored.join(", ")));
        }
    }

    /// A problem that loses part of the scene but not all of it: `Scene::warnings` carries it to
    /// the caller, which shows it (the command line does, once); the log has it at debug level.
    fn warn(&mut self, message: String) {
        log::debug!("{}: {message}", self.file);
        self.scene.warnings.push(message);
    }

    fn finish(self) -> Result<Scene> {
        if self.scene.triangles.is_empty() {
            return Err(SceneError::NoTriangles { file: self.file.to_string(), warnings: self.scene.warnings });
        }
        Ok(self.scene)
    }

    // --- materials and textures

    /// Materials keep their glTF indices, so primitives can refer to them directly.
    fn load_materials(&mut self) -> Result<()> {
        for material in self.doc.materials() {
            let loaded = self.material(&material)?;
            self.scene.materials.push(loaded);
        }
        Ok(())
    }

    fn material(&mut self, m: &gltf::Material) -> Result<Material> {
        let index = m.index().unwrap_or(0);
        let name = m.name().map_or_else(|| format!("material {index}"), str::to_string);
        let pbr = m.pbr_metallic_roughness();
        let base_color_texture = match pbr.base_color_texture() {
            Some(info) => Some(self.colour_texture(&info, &name, "baseColorTexture")?),
            None => None,
        };
        let emissive_texture = match m.emissive_texture() {
            Some(info) => Some(self.colour_texture(&info, &name, "emissiveTexture")?),
            None => None,
        };
        self.warn_of_unrendered_parts(m, &name);
        let strength = m.emissive_strength().unwrap_or(1.0);
        // Negative radiance has no meaning: the light samplers would disagree about it (the
        // hierarchy drops a light without power, uniform selection keeps it).
        let emission = Vec3::from(m.emissive_factor()) * strength;
        if !emission.is_finite() || emission.min_element() < 0.0 {
            return Err(SceneError::BadEmission { file: self.file.to_string(), material: name, emission });
        }
        Ok(Material {
            base_color: pbr.base_color_factor(),
            base_color_texture,
            metallic: pbr.metallic_factor(),
            roughness: pbr.roughness_factor(),
            emission,
            emissive_texture,
            double_sided: m.double_sided(),
            name,
        })
    }

    /// One warning naming what of material `m` the renderer leaves out, so that an image without
    /// it is not silently wrong (the occlusion texture is left out by design: a path tracer
    /// computes occlusion).
    fn warn_of_unrendered_parts(&mut self, m: &gltf::Material, name: &str) {
        let mut parts = Vec::new();
        if m.pbr_metallic_roughness().metallic_roughness_texture().is_some() {
            parts.push("metallicRoughnessTexture (the metallic and roughness factors are used)".to_string());
        }
        if m.normal_texture().is_some() {
            parts.push("normalTexture (the mesh's normals are used)".to_string());
        }
        match m.alpha_mode() {
            gltf::material::AlphaMode::Opaque => {}
            gltf::material::AlphaMode::Mask => parts.push("alphaMode MASK (rendered opaque)".to_string()),
            gltf::material::AlphaMode::Blend => parts.push("alphaMode BLEND (rendered opaque)".to_string()),
        }
        if !parts.is_empty() {
            self.warn(format!("material \"{name}\": not rendered: {}", parts.join(", ")));
        }
    }

    /// A base colour or emissive texture: colour data, so sRGB-encoded.
    fn colour_texture(&mut self, info: &gltf::texture::Info, material: &str, slot: &str) -> Result<u32> {
        if info.tex_coord() != 0 {
            self.warn(format!(
                "material \"{material}\": {slot} uses TEXCOORD_{}; only TEXCOORD_0 is loaded",
                info.tex_coord()
            ));
        }
        self.texture(&info.texture(), true)
    }

    fn texture(&mut self, texture: &gltf::Texture, srgb: bool) -> Result<u32> {
        if let Some(index) = self.textures[texture.index()] {
            self.scene.textures[index as usize].srgb |= srgb;
            return Ok(index);
        }
        let image = self.image(&texture.source())?;
        let s = texture.sampler();
        let sampler = Sampler {
            nearest: s.mag_filter() == Some(gltf::texture::MagFilter::Nearest),
            wrap_s: wrap(s.wrap_s()),
            wrap_t: wrap(s.wrap_t()),
        };
        self.scene.textures.push(Texture {
            width: image.width,
            height: image.height,
            rgba8: image.rgba8.clone(),
            srgb,
            sampler,
        });
        let index = self.scene.textures.len() as u32 - 1;
        self.textures[texture.index()] = Some(index);
        Ok(index)
    }

    /// Decodes an image (PNG or JPEG, any channel layout) to RGBA8.
    fn image(&mut self, image: &gltf::Image) -> Result<std::rc::Rc<DecodedImage>> {
        if let Some(decoded) = &self.images[image.index()] {
            return Ok(decoded.clone());
        }
        let label = match image.name() {
            Some(name) => format!("\"{name}\" (#{})", image.index()),
            None => format!("#{}", image.index()),
        };
        let bytes = match image.source() {
            gltf::image::Source::View { view, .. } => {
                // In range: check_views ran.
                let buffer = &self.buffers[view.buffer().index()];
                buffer[view.offset()..view.offset() + view.length()].to_vec()
            }
            gltf::image::Source::Uri { uri, .. } => read_uri(uri, self.base, self.file, &format!("image {label}"))?,
        };
        let decoded = image::load_from_memory(&bytes).map_err(|e| SceneError::Image {
            file: self.file.to_string(),
            image: label,
            reason: e.to_string(),
        })?;
        let rgba = decoded.to_rgba8();
        let decoded =
            std::rc::Rc::new(DecodedImage { width: rgba.width(), height: rgba.height(), rgba8: rgba.into_raw() });
        self.images[image.index()] = Some(decoded.clone());
        Ok(decoded)
    }

    fn material_index(&mut self, primitive: &gltf::Primitive) -> u32 {
        if let Some(index) = primitive.material().index() {
            return index as u32;
        }
        *self.default_material.get_or_insert_with(|| {
            self.scene.materials.push(Material::default());
            self.scene.materials.len() as u32 - 1
        })
    }

    // --- node hierarchy

    /// Depth-first over the default scene (else scene 0, else every root node),
    /// accumulating transforms. Iterative, with a depth limit, so that a cyclic
    /// hierarchy is an error rather than a stack overflow.
    fn walk_nodes(&mut self) -> Result<()> {
        let doc = self.doc;
        let parents = self.parent_counts()?;
        let roots: Vec<gltf::Node> = match doc.default_scene().or_else(|| doc.scenes().next()) {
            Some(scene) => scene.nodes().collect(),
            None => doc.nodes().filter(|n| parents[n.index()] == 0).collect(),
        };
        let max_depth = doc.nodes().len();
        let mut stack: Vec<(gltf::Node, Mat4, usize)> =
            roots.into_iter().rev().map(|n| (n, Mat4::IDENTITY, 0)).collect();
        while let Some((node, parent, depth)) = stack.pop() {
            if depth >= max_depth {
                return Err(self.bad_hierarchy(format!("node {} is part of a cycle", node.index())));
            }
            let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
            self.visit(&node, world)?;
            let children: Vec<gltf::Node> = node.children().collect();
            stack.extend(children.into_iter().rev().map(|child| (child, world, depth + 1)));
        }
        Ok(())
    }

    /// How many parents each node has; glTF allows at most one (a tree, not a DAG, which
    /// could otherwise blow up exponentially).
    fn parent_counts(&self) -> Result<Vec<u32>> {
        let mut parents = vec![0u32; self.doc.nodes().len()];
        for node in self.doc.nodes() {
            for child in node.children() {
                parents[child.index()] += 1;
                if parents[child.index()] > 1 {
                    return Err(self.bad_hierarchy(format!("node {} has several parents", child.index())));
                }
            }
        }
        Ok(parents)
    }

    fn bad_hierarchy(&self, reason: String) -> SceneError {
        SceneError::BadHierarchy { file: self.file.to_string(), reason }
    }

    fn visit(&mut self, node: &gltf::Node, world: Mat4) -> Result<()> {
        if let Some(mesh) = node.mesh() {
            if node.skin().is_some() {
                self.warn(format!("node {}: skinning ignored, mesh drawn in bind pose", node.index()));
            }
            for primitive in mesh.primitives() {
                self.primitive(&mesh, &primitive, world)?;
            }
        }
        if let Some(light) = node.light() {
            self.light(node, &light, world)?;
        }
        if let Some(camera) = node.camera() {
            self.camera(node, &camera, world);
        }
        Ok(())
    }

    // --- geometry

    fn primitive(&mut self, mesh: &gltf::Mesh, primitive: &gltf::Primitive, world: Mat4) -> Result<()> {
        let label = PrimitiveLabel { mesh: mesh_label(mesh), primitive: primitive.index() };
        let mode = primitive.mode();
        if !matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
            self.warn(format!("{label}: skipped a {mode:?} primitive (only triangles are rendered)"));
            return Ok(());
        }
        if primitive.get(&Semantic::Colors(0)).is_some() {
            self.warn(format!("{label}: its vertex colours (COLOR_0) are not rendered"));
        }
        let data = self.read_primitive(primitive, &label)?;
        let material = self.material_index(primitive);
        self.emit(&data, world, material, &label)
    }

    fn read_primitive(&mut self, primitive: &gltf::Primitive, label: &PrimitiveLabel) -> Result<PrimitiveData> {
        let buffers = self.buffers;
        let reader = primitive.reader(|b| buffers.get(b.index()).map(Vec::as_slice));
        let unreadable = |a: gltf::Accessor| self.invalid_accessor(&a, label, "data cannot be read");

        let position = primitive.get(&Semantic::Positions).ok_or_else(|| SceneError::MissingPosition {
            file: self.file.to_string(),
            mesh: label.mesh.clone(),
            primitive: label.primitive,
        })?;
        self.expect_type(&position, label, "POSITION", Dimensions::Vec3, &[DataType::F32])?;
        let positions: Vec<Vec3> = match reader.read_positions() {
            Some(it) => it.map(Vec3::from).collect(),
            None => return Err(unreadable(position)),
        };
        let vertex_count = positions.len();

        let normals = match primitive.get(&Semantic::Normals) {
            Some(a) => {
                self.expect_type(&a, label, "NORMAL", Dimensions::Vec3, &[DataType::F32])?;
                self.expect_count(&a, label, "NORMAL", vertex_count)?;
                Some(reader.read_normals().ok_or_else(|| unreadable(a))?.map(Vec3::from).collect())
            }
            None => None,
        };
        let uvs = match primitive.get(&Semantic::TexCoords(0)) {
            Some(a) => {
                let types = [DataType::F32, DataType::U8, DataType::U16];
                self.expect_type(&a, label, "TEXCOORD_0", Dimensions::Vec2, &types)?;
                self.expect_count(&a, label, "TEXCOORD_0", vertex_count)?;
                let it = reader.read_tex_coords(0).ok_or_else(|| unreadable(a))?;
                Some(it.into_f32().map(Vec2::from).collect())
            }
            None => None,
        };
        let indices: Vec<u32> = match primitive.indices() {
            Some(a) => {
                let types = [DataType::U8, DataType::U16, DataType::U32];
                self.expect_type(&a, label, "indices", Dimensions::Scalar, &types)?;
                reader.read_indices().ok_or_else(|| unreadable(a))?.into_u32().collect()
            }
            None => (0..vertex_count as u32).collect(),
        };
        if let Some(&index) = indices.iter().find(|&&i| i as usize >= vertex_count) {
            return Err(SceneError::IndexOutOfRange {
                file: self.file.to_string(),
                mesh: label.mesh.clone(),
                primitive: label.primitive,
                index,
                vertex_count,
            });
        }
        let mode = primitive.mode();
        if mode == Mode::Triangles && !indices.len().is_multiple_of(3) {
            self.warn(format!("{label}: ignored {} trailing indices", indices.len() % 3));
        }
        Ok(PrimitiveData { positions, normals, uvs, triangles: assemble_triangles(mode, &indices) })
    }

    fn invalid_accessor(&self, accessor: &gltf::Accessor, label: &PrimitiveLabel, reason: &str) -> SceneError {
        SceneError::InvalidAccessor {
            file: self.file.to_string(),
            accessor: accessor.index(),
            reason: format!("{label}: {reason}"),
        }
    }

    fn expect_type(
        &self,
        accessor: &gltf::Accessor,
        label: &PrimitiveLabel,
        semantic: &str,
        dimensions: Dimensions,
        types: &[DataType],
    ) -> Result<()> {
        if accessor.dimensions() == dimensions && types.contains(&accessor.data_type()) {
            return Ok(());
        }
        let reason = format!(
            "{semantic} must be {dimensions:?} of {types:?}, not {:?} of {:?}",
            accessor.dimensions(),
            accessor.data_type()
        );
        Err(self.invalid_accessor(accessor, label, &reason))
    }

    fn expect_count(
        &self,
        accessor: &gltf::Accessor,
        label: &PrimitiveLabel,
        semantic: &str,
        count: usize,
    ) -> Result<()> {
        if accessor.count() == count {
            return Ok(());
        }
        let reason = format!("{semantic} has {} elements but POSITION has {count}", accessor.count());
        Err(self.invalid_accessor(accessor, label, &reason))
    }

    /// Appends one primitive instance in world space. Vertices with a usable stored normal
    /// are shared between triangles; a vertex without one (no NORMAL attribute, or a zero /
    /// NaN normal) is duplicated per triangle with that triangle's face normal.
    fn emit(&mut self, data: &PrimitiveData, world: Mat4, material: u32, label: &PrimitiveLabel) -> Result<()> {
        let normal_matrix = Mat3::from_mat4(world).inverse().transpose();
        // A mirroring transform turns counter-clockwise into clockwise: swap two corners so
        // that the geometric front (CCW) stays on the side the normals point to.
        let mirrored = world.determinant() < 0.0;

        let positions: Vec<Vec3> = data.positions.iter().map(|&p| world.transform_point3(p)).collect();
        if let Some(vertex) = positions.iter().position(|p| !p.is_finite()) {
            return Err(SceneError::NonFinitePosition {
                file: self.file.to_string(),
                mesh: label.mesh.clone(),
                primitive: label.primitive,
                vertex,
                position: positions[vertex],
            });
        }
        let normals: Vec<Option<Vec3>> = match &data.normals {
            Some(ns) => ns.iter().map(|&n| (normal_matrix * n).try_normalize()).collect(),
            None => vec![None; positions.len()],
        };
        let uv = |i: usize| data.uvs.as_ref().map_or(Vec2::ZERO, |uvs| uvs[i]);

        let vertices = &mut self.scene.vertices;
        let mut push = |position: Vec3, normal: Vec3, uv: Vec2| {
            vertices.push(Vertex { position, normal, uv });
            vertices.len() as u32 - 1
        };
        let mut shared = vec![u32::MAX; positions.len()];
        let mut degenerate = 0usize;
        for &[a, b, c] in &data.triangles {
            let corners = if mirrored { [a, c, b] } else { [a, b, c] };
            let [p0, p1, p2] = corners.map(|i| positions[i as usize]);
            // Zero-area triangles have no normal and no area to emit or be hit from.
            let Some(face) = (p1 - p0).cross(p2 - p0).try_normalize() else {
                degenerate += 1;
                continue;
            };
            let indices = corners.map(|i| {
                let i = i as usize;
                match normals[i] {
                    Some(normal) => {
                        if shared[i] == u32::MAX {
                            shared[i] = push(positions[i], normal, uv(i));
                        }
                        shared[i]
                    }
                    None => push(positions[i], face, uv(i)),
                }
            });
            self.scene.triangles.push(Triangle { indices, material });
        }
        if degenerate > 0 {
            self.warn(format!("{label}: skipped {degenerate} degenerate (zero-area) triangles"));
        }
        Ok(())
    }

    // --- lights and cameras

    fn light(&mut self, node: &gltf::Node, light: &gltf::khr_lights_punctual::Light, world: Mat4) -> Result<()> {
        let name = light.name().or(node.name()).map_or_else(|| format!("light {}", light.index()), str::to_string);
        let kind = match light.kind() {
            gltf::khr_lights_punctual::Kind::Point => PunctualKind::Point,
            gltf::khr_lights_punctual::Kind::Spot { inner_cone_angle, outer_cone_angle } => {
                PunctualKind::Spot { inner_cone: inner_cone_angle, outer_cone: outer_cone_angle }
            }
            gltf::khr_lights_punctual::Kind::Directional => {
                self.warn(format!("light \"{name}\": directional lights are not supported yet; skipped"));
                return Ok(());
            }
        };
        if let Some(range) = light.range() {
            // KHR_lights_punctual's range asks for a falloff to zero at that distance, which these
            // samplers' bounds and every other light here do not have: said, not silently dropped.
            self.warn(format!(
                "light \"{name}\": its range ({range}) is ignored: it falls off as 1/d² without a cutoff"
            ));
        }
        let intensity = Vec3::from(light.color()) * light.intensity();
        if !intensity.is_finite() || intensity.min_element() < 0.0 {
            return Err(SceneError::BadLight { file: self.file.to_string(), light: name, intensity });
        }
        let position = world.transform_point3(Vec3::ZERO);
        if !position.is_finite() {
            self.warn(format!("light \"{name}\": non-finite position (its node's transform); skipped"));
            return Ok(());
        }
        // A spot under a degenerate (zero-scale) transform has no direction; keep -Z.
        let direction = world.transform_vector3(Vec3::NEG_Z).try_normalize().unwrap_or(Vec3::NEG_Z);
        self.scene.punctual_lights.push(PunctualLight { name, position, direction, intensity, kind });
        Ok(())
    }

    fn camera(&mut self, node: &gltf::Node, camera: &gltf::Camera, world: Mat4) {
        let name = camera
            .name()
            .or(node.name())
            .map_or_else(|| format!("camera {}", self.scene.cameras.len()), str::to_string);
        let yfov = match camera.projection() {
            gltf::camera::Projection::Perspective(p) => p.yfov(),
            gltf::camera::Projection::Orthographic(_) => {
                self.warn(format!("camera \"{name}\": orthographic cameras are not supported; skipped"));
                return;
            }
        };
        if !(yfov > 0.0 && yfov < std::f32::consts::PI) {
            self.warn(format!("camera \"{name}\": yfov {yfov} is not in (0, π); skipped"));
            return;
        }
        let Some(camera_to_world) = without_scale(world) else {
            self.warn(format!("camera \"{name}\": degenerate transform; skipped"));
            return;
        };
        self.scene.cameras.push(Camera { name, camera_to_world, yfov });
    }
}

/// The rigid part of `m`: Gram–Schmidt keeps the viewing axis (Z) exactly and the up
/// axis (Y) as close as possible; X is rebuilt so the frame is right-handed (a mirrored
/// camera would flip the image).
fn without_scale(m: Mat4) -> Option<Mat4> {
    let z = m.z_axis.truncate().try_normalize()?;
    let y_in = m.y_axis.truncate();
    let y = (y_in - z * z.dot(y_in)).try_normalize()?;
    let x = y.cross(z);
    let t = m.w_axis.truncate();
    t.is_finite().then(|| Mat4::from_cols(x.extend(0.0), y.extend(0.0), z.extend(0.0), t.extend(1.0)))
}

fn wrap(mode: gltf::texture::WrappingMode) -> Wrap {
    match mode {
        gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
        gltf::texture::WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
        gltf::texture::WrappingMode::ClampToEdge => Wrap::ClampToEdge,
    }
}

/// Triangles from a triangle list, strip or fan, keeping glTF's counter-clockwise winding
/// (every other strip triangle has its last two corners swapped).
fn assemble_triangles(mode: Mode, indices: &[u32]) -> Vec<[u32; 3]> {
    let n = indices.len();
    match mode {
        Mode::Triangles => indices.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        Mode::TriangleStrip => (0..n.saturating_sub(2))
            .map(|i| {
                let [a, b, c] = [indices[i], indices[i + 1], indices[i + 2]];
                if i % 2 == 0 {
                    [a, b, c]
                } else {
                    [a, c, b]
                }
            })
            .collect(),
        Mode::TriangleFan => (1..n.saturating_sub(1)).map(|i| [indices[0], indices[i], indices[i + 1]]).collect(),
        _ => Vec::new(),
    }
}
