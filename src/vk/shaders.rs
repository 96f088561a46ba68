//! Where SPIR-V comes from: embedded at build time by build.rs (glslangValidator), or compiled at
//! start-up from a directory of GLSL with shaderc (`--shader-dir`), so that researchers can edit
//! sampling code without rebuilding.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context as _, Result};

use super::variants::compilations;

mod embedded {
    include!(concat!(env!("OUT_DIR"), "/shaders.rs"));
}

/// Test probes live in this folder of `glsl/`: a `--shader-dir` need not carry them.
pub const PROBE_FOLDER: &str = "probes";

/// All compute shaders by name (the file stem of `glsl/FOLDER/NAME.comp`; names are unique).
pub struct ShaderLibrary {
    origin: String,
    spirv: HashMap<String, Vec<u32>>,
}

fn words(bytes: &[u8]) -> Result<Vec<u32>> {
    ash::util::read_spv(&mut std::io::Cursor::new(bytes)).context("malformed SPIR-V")
}

impl ShaderLibrary {
    /// The SPIR-V that build.rs compiled into the binary.
    pub fn embedded() -> Result<Self> {
        let spirv = embedded::EMBEDDED
            .iter()
            .map(|(name, _, bytes)| Ok((name.to_string(), words(bytes)?)))
            .collect::<Result<_>>()?;
        Ok(Self { origin: "embedded".into(), spirv })
    }

    /// Compiles every `DIR/**/*.comp` with shaderc, includes beside the including file or from
    /// `DIR`, as build.rs does. Every shader the binary embeds must be there, except the probes.
    pub fn compile_dir(dir: &Path) -> Result<Self> {
        let include_dir = dir.to_path_buf();
        std::fs::read_dir(dir).with_context(|| format!("--shader-dir {}: cannot read the directory", dir.display()))?;
        let mut files: Vec<PathBuf> =
            files_under(dir).into_iter().filter(|p| p.extension().is_some_and(|e| e == "comp")).collect();
        files.sort();
        if files.is_empty() {
            bail!("--shader-dir {}: no .comp shaders in it", dir.display());
        }
        let compiler = shaderc::Compiler::new().map_err(|e| anyhow!("shaderc: {e}"))?;
        let mut options = shaderc::CompileOptions::new().map_err(|e| anyhow!("shaderc: {e}"))?;
        options.set_target_env(shaderc::TargetEnv::Vulkan, shaderc::EnvVersion::Vulkan1_2 as u32);
        options.set_source_language(shaderc::SourceLanguage::GLSL);
        // As build.rs runs glslangValidator: unoptimized, so both paths give the same SPIR-V results.
        options.set_optimization_level(shaderc::OptimizationLevel::Zero);
        let inc = include_dir.clone();
        options.set_include_callback(move |name, kind, from, _depth| {
            let mut candidates = Vec::new();
            if kind == shaderc::IncludeType::Relative {
                if let Some(parent) = Path::new(from).parent() {
                    candidates.push(parent.join(name));
                }
            }
            candidates.push(inc.join(name));
            for c in candidates {
                if let Ok(content) = std::fs::read_to_string(&c) {
                    return Ok(shaderc::ResolvedInclude { resolved_name: c.display().to_string(), content });
                }
            }
            Err(format!("cannot find include \"{name}\" (looked beside {from} and in {})", inc.display()))
        });

        let mut spirv = HashMap::new();
        let mut errors = Vec::new();
        for file in &files {
            let name = file.file_stem().unwrap().to_string_lossy().to_string();
            let source = std::fs::read_to_string(file).with_context(|| format!("reading {}", file.display()))?;
            let tag = file.display().to_string();
            let compilations = match compilations(&name, &source) {
                Ok(c) => c,
                Err(e) => {
                    errors.push(format!("{tag}: {e}"));
                    continue;
                }
            };
            for (key, defines) in compilations {
                let mut with = options.clone();
                for (k, v) in &defines {
                    with.add_macro_definition(k, v.as_deref());
                }
                match compiler.compile_into_spirv(&source, shaderc::ShaderKind::Compute, &tag, "main", Some(&with)) {
                    Ok(artifact) => {
                        spirv.insert(key, artifact.as_binary().to_vec());
                    }
                    Err(e) => errors.push(format!("{e}")),
                }
            }
        }
        if !errors.is_empty() {
            bail!("GLSL compilation failed in --shader-dir {}:\n{}", dir.display(), errors.join("\n"));
        }
        // A directory must provide every pass the binary knows, or the renderer would mix sources.
        let missing: Vec<_> = embedded::EMBEDDED
            .iter()
            .filter(|(n, folder, _)| *folder != PROBE_FOLDER && !spirv.contains_key(*n))
            .map(|(n, folder, _)| format!("{folder}/{n}"))
            .collect();
        if !missing.is_empty() {
            bail!(
                "--shader-dir {} lacks {}",
                dir.display(),
                missing
                    .iter()
                    .map(|n| match n.split_once('.') {
                        Some((stem, variant)) => format!("the `// variant {variant}` of {stem}.comp"),
                        None => format!("{n}.comp"),
                    })
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        log::info!("compiled {} shaders from {}", spirv.len(), dir.display());
        Ok(Self { origin: dir.display().to_string(), spirv })
    }

    /// Names of the embedded shaders and the `glsl/` folder each is in.
    pub fn embedded_names() -> impl Iterator<Item = (&'static str, &'static str)> {
        embedded::EMBEDDED.iter().map(|(name, folder, _)| (*name, *folder))
    }

    pub fn from_option(dir: Option<&Path>) -> Result<Self> {
        match dir {
            Some(d) => Self::compile_dir(d),
            None => Self::embedded(),
        }
    }

    pub fn get(&self, name: &str) -> Result<&[u32]> {
        self.spirv
            .get(name)
            .map(Vec::as_slice)
            .ok_or_else(|| anyhow!("no shader {name}.comp in the {} shaders", self.origin))
    }
}

/// Every file below `dir` (unreadable folders are skipped: their shaders show up as missing).
fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let path = entry.path();
        if path.is_dir() {
            files.extend(files_under(&path));
        } else {
            files.push(path);
        }
    }
    files
}
