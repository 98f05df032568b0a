// tests/output/validate_gltf.mjs — validates one .glb/.gltf with Khronos' glTF validator and prints its
// report as JSON on stdout (exit 0 when the validator ran, whatever it found; 2 when it could not run).
//   node validate_gltf.mjs FILE VALIDATOR_DIR
// VALIDATOR_DIR is the npm prefix that scripts/install-gltf-validator.sh installed gltf-validator into.
import { createRequire } from 'node:module';
import { readFileSync } from 'node:fs';
import { resolve, basename } from 'node:path';

const [file, validatorDir] = process.argv.slice(2);
if (!file || !validatorDir) {
  console.error('usage: node validate_gltf.mjs FILE VALIDATOR_DIR');
  process.exit(2);
}
let validator;
try {
  validator = createRequire(resolve(validatorDir) + '/')('gltf-validator');
} catch (e) {
  console.error(`validate_gltf: cannot load gltf-validator from ${validatorDir}: ${e.message}`);
  process.exit(2);
}
try {
  const bytes = new Uint8Array(readFileSync(file));
  // maxIssues 0 means no limit: the test wants to report every warning.
  const report = await validator.validateBytes(bytes, { uri: basename(file), maxIssues: 0 });
  console.log(JSON.stringify(report));
} catch (e) {
  console.error(`validate_gltf: ${file}: ${e.message ?? e}`);
  process.exit(2);
}
