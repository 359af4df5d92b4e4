// Validates a .glb with the Khronos glTF validator (npm gltf-validator): prints the report's
// counts and every issue, exits 0 only with no errors and no warnings, 2 when the validator is
// not installed (deploy/setup.sh installs it), 1 otherwise.
'use strict';
const fs = require('fs');
const path = require('path');

let validator;
try {
  validator = require(path.join(__dirname, 'node_modules', 'gltf-validator'));
} catch (e) {
  console.error('gltf-validator is not installed in ' + __dirname + '/node_modules: run deploy/setup.sh');
  process.exit(2);
}

const file = process.argv[2];
validator.validateBytes(new Uint8Array(fs.readFileSync(file)), {uri: path.basename(file), maxIssues: 100})
  .then((report) => {
    const i = report.issues;
    console.log(`validator ${report.validatorVersion}: ${i.numErrors} errors, ${i.numWarnings} warnings, ` +
                `${i.numInfos} infos, ${i.numHints} hints`);
    for (const m of i.messages) console.log(`  severity ${m.severity} ${m.code} ${m.pointer || ''}: ${m.message}`);
    process.exit(i.numErrors === 0 && i.numWarnings === 0 ? 0 : 1);
  })
  .catch((error) => {
    console.error('validation failed: ' + error);
    process.exit(1);
  });
