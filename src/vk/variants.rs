// Shader variants: a `.comp` asks to be compiled once more per line `// variant NAME: MACRO[=VALUE] …`
// with those macros defined; the variant's SPIR-V is named `STEM.NAME`. Read by build.rs (which
// `include!`s this file, so it uses nothing from the crate) and by `ShaderLibrary::compile_dir`:
// the embedded and the run-time-compiled libraries hold the same variants.

/// Macros to define and their values (None: defined without a value).
pub type Defines = Vec<(String, Option<String>)>;

/// One extra compilation of a shader.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Variant {
    /// Appended to the file stem after a dot.
    pub name: String,
    pub defines: Defines,
}

/// The variants a shader's source declares, in order.
pub fn shader_variants(source: &str) -> Result<Vec<Variant>, String> {
    let mut variants = Vec::new();
    for (line_no, line) in source.lines().enumerate() {
        let Some(rest) = line.trim_start().strip_prefix("// variant ") else {
            continue;
        };
        let Some((name, macros)) = rest.split_once(':') else {
            return Err(format!("line {}: expected `// variant NAME: MACRO[=VALUE] …`", line_no + 1));
        };
        let name = name.trim();
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(format!("line {}: variant name {name:?} must be letters, digits and _", line_no + 1));
        }
        let defines: Defines = macros
            .split_whitespace()
            .map(|m| match m.split_once('=') {
                Some((k, v)) => (k.to_string(), Some(v.to_string())),
                None => (m.to_string(), None),
            })
            .collect();
        if defines.is_empty() {
            return Err(format!("line {}: variant {name} defines no macro", line_no + 1));
        }
        variants.push(Variant { name: name.to_string(), defines });
    }
    Ok(variants)
}

/// Every compilation of the shader `stem` with `source`: the plain one named `stem`, then each
/// variant as `stem.NAME`, with the macros it defines.
pub fn compilations(stem: &str, source: &str) -> Result<Vec<(String, Defines)>, String> {
    let plain = (stem.to_string(), Vec::new());
    let variants = shader_variants(source)?.into_iter().map(|v| (format!("{stem}.{}", v.name), v.defines));
    Ok(std::iter::once(plain).chain(variants).collect())
}
