// Validate glTF/GLB files with the Khronos glTF validator (the npm package gltf-validator).
// Usage: node gltf_validate.mjs FILE...   Prints one JSON report summary per file, one a line:
// {"file", "errors", "warnings", "infos", "hints", "messages": [{code, message, pointer, severity}]}.
// The package is found through NODE_PATH (tests/support/node.py sets it).
import { createRequire } from "node:module";
import { readFileSync } from "node:fs";

const require = createRequire(import.meta.url);
const validator = require("gltf-validator");

for (const file of process.argv.slice(2)) {
  const report = await validator.validateBytes(new Uint8Array(readFileSync(file)), {
    uri: file, maxIssues: 0, writeTimestamp: false,
  });
  const issues = report.issues;
  console.log(JSON.stringify({
    file, validator: report.validatorVersion,
    errors: issues.numErrors, warnings: issues.numWarnings, infos: issues.numInfos, hints: issues.numHints,
    messages: issues.messages.map(({ code, message, pointer, severity }) => ({ code, message, pointer, severity })),
  }));
}
