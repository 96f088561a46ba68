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

/// All compute shaders by name (file stem of `glsl/NAME.comp`).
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
            .map(|(name, bytes)| Ok((name.to_string(), words(bytes)?)))
            .collect::<Result<_>>()?;
        Ok(Self { origin: "embedded".into(), spirv })
    }

    /// Compiles every `DIR/*.comp` with shaderc, includes from `DIR/include/`, as build.rs does.
    pub fn compile_dir(dir: &Path) -> Result<Self> {
        let include_dir = dir.join("include");
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
            .with_context(|| format!("--shader-dir {}: cannot read the directory", dir.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "comp"))
            .collect();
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
        let missing: Vec<_> = embedded::EMBEDDED.iter().map(|(n, _)| *n).filter(|n| !spirv.contains_key(*n)).collect();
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
