// tests/output/validate_gltf.mjs — validates .glb/.gltf files with Khronos' glTF validator and prints each
// report as one line of JSON on stdout, in the order of the files (exit 0 when the validator ran, whatever
// it found; 2 when it could not run). One node process for many files: loading the validator costs seconds.
//   node validate_gltf.mjs VALIDATOR_DIR FILE...
// VALIDATOR_DIR is the npm prefix that scripts/install-gltf-validator.sh installed gltf-validator into.
import { createRequire } from 'node:module';
import { readFileSync } from 'node:fs';
import { resolve, basename } from 'node:path';

const [validatorDir, ...files] = process.argv.slice(2);
if (!validatorDir || files.length === 0) {
  console.error('usage: node validate_gltf.mjs VALIDATOR_DIR FILE...');
  process.exit(2);
}
let validator;
try {
  validator = createRequire(resolve(validatorDir) + '/')('gltf-validator');
} catch (e) {
  console.error(`validate_gltf: cannot load gltf-validator from ${validatorDir}: ${e.message}`);
  process.exit(2);
}
for (const file of files) {
  try {
    const bytes = new Uint8Array(readFileSync(file));
    // maxIssues 0 means no limit: the tests report every warning.
    const report = await validator.validateBytes(bytes, { uri: basename(file), maxIssues: 0 });
    console.log(JSON.stringify(report));
  } catch (e) {
    console.error(`validate_gltf: ${file}: ${e.message ?? e}`);
    process.exit(2);
  }
}
