// Runs the Khronos glTF-Validator over the files given after the validator's install folder.
// Prints every error and warning with its JSON pointer; exits 1 if any file has an error.
// Usage: node .ci/validate-scenes.mjs CACHE_DIR FILE.gltf...
import { createRequire } from "node:module";
import { readFile } from "node:fs/promises";
import path from "node:path";

const [cache, ...files] = process.argv.slice(2);
if (!cache || files.length === 0) {
  console.error("usage: node .ci/validate-scenes.mjs CACHE_DIR FILE.gltf...");
  process.exit(2);
}
const require = createRequire(path.resolve(cache, "package.json"));
const validator = require("gltf-validator");

const SEVERITY = ["error", "warning", "info", "hint"];
let failed = 0;
for (const file of files) {
  const bytes = new Uint8Array(await readFile(file));
  const report = await validator.validateBytes(bytes, {
    uri: path.basename(file),
    maxIssues: 0, // no limit
    // Buffers and images referred to by relative URI (the committed scenes embed theirs).
    externalResourceFunction: (uri) =>
      readFile(path.resolve(path.dirname(file), decodeURIComponent(uri))).then(
        (b) => new Uint8Array(b),
      ),
  });
  const { numErrors, numWarnings, numInfos, messages } = report.issues;
  console.log(`${file}: ${numErrors} errors, ${numWarnings} warnings, ${numInfos} infos`);
  for (const m of messages) {
    if (m.severity <= 1) {
      console.log(`  ${SEVERITY[m.severity]} ${m.code} at ${m.pointer ?? "?"}: ${m.message}`);
    }
  }
  if (numErrors > 0) {
    failed += 1;
  }
}
if (failed > 0) {
  console.error(`validate-scenes: ${failed} of ${files.length} files have errors`);
  process.exit(1);
}
