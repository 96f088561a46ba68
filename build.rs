//! Compiles every `glsl/**/*.comp` to SPIR-V with Debian's `glslangValidator` (includes resolved
//! beside the including file, then from `glsl/`) and embeds the result,
//! and adds the static glslang / SPIRV-Tools archives that Debian's `libshaderc_combined.a` lacks
//! (see ../shared/NOTES-platform.md: the Debian shaderc is under-linked).

use std::env;
use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

const GLSLANG: &str = "glslangValidator";

// `// variant NAME: MACRO…` lines: the same parser ShaderLibrary::compile_dir uses.
include!("src/vk/variants.rs");

fn main() {
    let manifest = PathBuf::from(env::var("CARGO_MANIFEST_DIR").unwrap());
    let out_dir = PathBuf::from(env::var("OUT_DIR").unwrap());
    let glsl = manifest.join("glsl");

    println!("cargo:rerun-if-changed=build.rs");
    let files = files_under(&glsl);
    for path in files.iter().chain(&directories_under(&glsl)) {
        println!("cargo:rerun-if-changed={}", path.display());
    }

    let shaders: Vec<&PathBuf> = files.iter().filter(|p| p.extension().is_some_and(|e| e == "comp")).collect();
    let mut table =
        String::from("/// SPIR-V of every `glsl/**/*.comp` by name, with the folder it is in, compiled by build.rs.\n");
    table.push_str("pub const EMBEDDED: &[(&str, &str, &[u8])] = &[\n");
    let mut failures = Vec::new();
    let mut seen = std::collections::BTreeMap::new();
    for shader in shaders {
        let stem = shader.file_stem().unwrap().to_string_lossy().to_string();
        let folder = shader.parent().unwrap().strip_prefix(&glsl).unwrap().to_string_lossy().to_string();
        if let Some(other) = seen.insert(stem.clone(), shader.clone()) {
            failures.push(format!("{} and {}: shader names must be unique", other.display(), shader.display()));
        }
        let source = fs::read_to_string(shader).unwrap_or_default();
        let compilations = match compilations(&stem, &source) {
            Ok(c) => c,
            Err(e) => {
                failures.push(format!("{}: {e}", shader.display()));
                continue;
            }
        };
        for (name, defines) in compilations {
            let spv = out_dir.join(format!("{name}.spv"));
            match compile(shader, &glsl, &defines, &spv) {
                Ok(()) => writeln!(table, "    ({name:?}, {folder:?}, include_bytes!({:?})),", spv.display()).unwrap(),
                Err(message) => failures.push(message),
            }
        }
    }
    table.push_str("];\n");
    if !failures.is_empty() {
        for f in &failures {
            println!("cargo:warning={}", f.replace('\n', " | "));
        }
        panic!("GLSL compilation failed:\n{}", failures.join("\n"));
    }
    fs::write(out_dir.join("shaders.rs"), table).unwrap();

    link_debian_shaderc();
}

/// Every file below `dir`, sorted.
fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    for entry in fs::read_dir(dir).into_iter().flatten().flatten() {
        let path = entry.path();
        if path.is_dir() {
            files.extend(files_under(&path));
        } else if path.is_file() {
            files.push(path);
        }
    }
    files.sort();
    files
}

/// `dir` and every folder below it (so that a new file anywhere reruns build.rs).
fn directories_under(dir: &Path) -> Vec<PathBuf> {
    let mut dirs = vec![dir.to_path_buf()];
    for entry in fs::read_dir(dir).into_iter().flatten().flatten() {
        if entry.path().is_dir() {
            dirs.extend(directories_under(&entry.path()));
        }
    }
    dirs
}

fn compile(shader: &Path, include: &Path, defines: &[(String, Option<String>)], spv: &Path) -> Result<(), String> {
    let output = Command::new(GLSLANG)
        .args(["-V", "--target-env", "vulkan1.2", "-g0"])
        .arg("-I".to_string() + &include.display().to_string())
        .args(defines.iter().map(|(k, v)| match v {
            Some(v) => format!("-D{k}={v}"),
            None => format!("-D{k}"),
        }))
        .arg(shader)
        .arg("-o")
        .arg(spv)
        .output();
    let output = match output {
        Ok(o) => o,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            panic!(
                "`{GLSLANG}` was not found on PATH. It compiles the GLSL compute shaders; \
                 install the Debian package `glslang-tools` (apt-get install glslang-tools)."
            )
        }
        Err(e) => panic!("could not run `{GLSLANG}`: {e}"),
    };
    if output.status.success() {
        return Ok(());
    }
    // glslangValidator reports `ERROR: FILE:LINE: message` on stdout.
    let mut text = String::from_utf8_lossy(&output.stdout).to_string();
    text.push_str(&String::from_utf8_lossy(&output.stderr));
    let errors: Vec<&str> = text.lines().filter(|l| l.contains("ERROR") || l.contains("error")).collect();
    let with = defines.iter().map(|(k, _)| format!(" -D{k}")).collect::<String>();
    Err(format!(
        "{}{with} ({}):\n{}",
        shader.display(),
        output.status,
        if errors.is_empty() { text.trim().to_string() } else { errors.join("\n") }
    ))
}

/// shaderc-sys with `prefer-static-linking` links `libshaderc_combined.a`; Debian's copy does not
/// contain glslang and SPIRV-Tools, so their static archives are added here.
fn link_debian_shaderc() {
    let dir = env::var("SHADERC_LIB_DIR").unwrap_or_else(|_| "/usr/lib/x86_64-linux-gnu".into());
    println!("cargo:rerun-if-env-changed=SHADERC_LIB_DIR");
    if !Path::new(&dir).join("libshaderc_combined.a").exists() {
        panic!(
            "libshaderc_combined.a not found in {dir}. `--shader-dir` compiles GLSL at run time with \
             shaderc; install the Debian packages `libshaderc-dev glslang-dev spirv-tools` \
             (or set SHADERC_LIB_DIR)."
        );
    }
    println!("cargo:rustc-link-search=native={dir}");
    for lib in [
        "glslang",
        "MachineIndependent",
        "GenericCodeGen",
        "OSDependent",
        "OGLCompiler",
        "SPIRV",
        "SPIRV-Tools-opt",
        "SPIRV-Tools",
    ] {
        if Path::new(&dir).join(format!("lib{lib}.a")).exists() {
            println!("cargo:rustc-link-lib=static={lib}");
        }
    }
    println!("cargo:rustc-link-lib=dylib=stdc++");
}
