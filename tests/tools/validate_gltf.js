#!/usr/bin/env node
// Validates glTF files with the Khronos glTF validator (npm gltf-validator).
// Usage: node validate_gltf.js FILE...   Prints, per file:
//   FILE errors=N warnings=N infos=N hints=N
// then each issue. Exit 0 when no file has an error or a warning, else 1.
'use strict';
const fs = require('fs');
const path = require('path');
const validator = require('gltf-validator');

(async () => {
  let bad = false;
  for (const file of process.argv.slice(2)) {
    const data = new Uint8Array(fs.readFileSync(file));
    const report = await validator.validateBytes(data, {
      uri: path.basename(file),
      format: file.endsWith('.glb') ? 'glb' : 'gltf',
      maxIssues: 0,
      writeTimestamp: false,
      externalResourceFunction: (uri) => Promise.reject(new Error('no external resources: ' + uri)),
    });
    const is = report.issues;
    console.log(`${file} errors=${is.numErrors} warnings=${is.numWarnings} infos=${is.numInfos} hints=${is.numHints}`);
    for (const m of is.messages) console.log(`  ${m.severity} ${m.code} ${m.pointer || ''} ${m.message}`);
    if (is.numErrors > 0 || is.numWarnings > 0) bad = true;
  }
  process.exit(bad ? 1 : 0);
})().catch((e) => { console.error(e); process.exit(2); });
