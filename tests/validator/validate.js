// Validate glTF/GLB files with the pinned Khronos glTF validator; used by tests/gltf_validator.py.
//
//   node validate.js FILE...     prints one JSON array: per file {file, numErrors, numWarnings,
//                                numInfos, numHints, messages: [{code, message, severity, pointer}]}
//
// External resources (.bin buffers, images) are read relative to each file. All files are validated
// in one process because starting node and loading the validator dominates the cost of a call.
"use strict";
const fs = require("fs");
const path = require("path");
const validator = require("gltf-validator");

async function validate(file) {
  const data = fs.readFileSync(file);
  const report = await validator.validateBytes(new Uint8Array(data), {
    uri: path.basename(file),
    maxIssues: 0,
    writeTimestamp: false,
    externalResourceFunction: (uri) =>
      new Promise((resolve, reject) => {
        fs.readFile(path.resolve(path.dirname(file), decodeURIComponent(uri)), (error, bytes) => {
          if (error) reject(error.toString());
          else resolve(new Uint8Array(bytes));
        });
      }),
  });
  const issues = report.issues;
  return {
    file,
    numErrors: issues.numErrors,
    numWarnings: issues.numWarnings,
    numInfos: issues.numInfos,
    numHints: issues.numHints,
    messages: issues.messages.map((m) => ({ code: m.code, message: m.message, severity: m.severity, pointer: m.pointer })),
  };
}

(async () => {
  const results = [];
  for (const file of process.argv.slice(2)) {
    try {
      results.push(await validate(file));
    } catch (error) {
      results.push({ file, numErrors: 1, numWarnings: 0, numInfos: 0, numHints: 0,
                     messages: [{ code: "VALIDATOR_FAILED", message: String(error), severity: 0 }] });
    }
  }
  process.stdout.write(JSON.stringify(results) + "\n");
})();
