// Validates .glb files with the Khronos glTF-Validator (npm package gltf-validator).
//   node validate.mjs NODE_MODULES_PARENT FILE.glb...
// Prints each file's error / warning / info / hint counts and every error and warning;
// exits 1 if any file has an error, 2 if the validator cannot be loaded.
import { createRequire } from 'node:module';
import { readFileSync } from 'node:fs';
import { join } from 'node:path';

const [prefix, ...files] = process.argv.slice(2);
let validator;
try {
  validator = createRequire(join(prefix, 'package.json'))('gltf-validator');
} catch (e) {
  console.error(`validate.mjs: cannot load gltf-validator from ${prefix}/node_modules: ${e.message}`);
  process.exit(2);
}
let failed = false;
for (const file of files) {
  const report = await validator.validateBytes(new Uint8Array(readFileSync(file)), { uri: file, maxIssues: 0 });
  const i = report.issues;
  console.log(`${file}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos, ${i.numHints} hints`);
  for (const m of i.messages) {
    if (m.severity <= 1) console.log(`  ${m.severity === 0 ? 'error' : 'warning'} ${m.code} ${m.pointer ?? ''}: ${m.message}`);
  }
  if (i.numErrors > 0) failed = true;
}
process.exit(failed ? 1 : 0);
