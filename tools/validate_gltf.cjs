// Validates glTF/GLB files with the Khronos validator; prints one JSON report per file.
//   NODE_PATH=<dir>/node_modules node tools/validate_gltf.cjs FILE...
const fs = require("fs");
const validator = require("gltf-validator");

async function main() {
  const reports = [];
  for (const path of process.argv.slice(2)) {
    const bytes = new Uint8Array(fs.readFileSync(path));
    const report = await validator.validateBytes(bytes, { uri: path, maxIssues: 100 });
    const issues = report.issues;
    reports.push({
      file: path,
      errors: issues.numErrors,
      warnings: issues.numWarnings,
      messages: issues.messages.filter((m) => m.severity <= 1).map((m) => `${m.code}: ${m.message} (${m.pointer || ""})`),
    });
  }
  process.stdout.write(JSON.stringify(reports));
}

main().catch((err) => {
  console.error(err);
  process.exit(1);
});
